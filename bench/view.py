"""How big `lbbc view`'s pages are and how fast they draw, in headless Chromium.

For each input (an output of `lbbc team`, `lifelong` or `plan --json`, or a saved field), the
page is written and opened in the system's Chromium through Playwright (a window of 1280 x
800 CSS pixels), then:
- play: the robots played for `--seconds` (at the fastest speed of the page's menu that is
  still playing at the end), frames counted (what ``window.lbbc.frames`` says, one per canvas
  redraw) and divided by the wall seconds;
- pan: the map dragged round a circle, one pointer move an animation frame, from a loop in
  the page itself (no round trip to Playwright between them), for `--seconds`;
- zoom: one wheel notch an animation frame, in and out, likewise.

    python bench/view.py [INPUT ...] [--big-team N STEPS] [--seconds 5]
                         [--out bench/results/view.md] [--shots bench/results]

A frame is counted once it is drawn; Chromium draws at most at its display rate (60 Hz
headless), so 60 frames a second is the ceiling.
"""

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from lbbc_taichi.view import write_view  # noqa: E402

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]


#: In the page, for `ms` milliseconds: one input event an animation frame (a wheel notch, in
#: and out, or a drag's move round a circle), then the redraws a second.
IN_PAGE = """([kind, ms]) => new Promise((done) => {
  const c = document.querySelector('#lbbc-canvas'), r = c.getBoundingClientRect();
  const x = r.left + r.width / 2, y = r.top + r.height / 2, at = { clientX: x, clientY: y,
    pointerId: 7, bubbles: true, cancelable: true };
  const f0 = lbbc.frames, t0 = performance.now();
  let k = 0;
  if (kind === 'pan') c.dispatchEvent(new PointerEvent('pointerdown', at));
  function step(now) {
    if (now - t0 > ms) {
      if (kind === 'pan') c.dispatchEvent(new PointerEvent('pointerup', at));
      done((lbbc.frames - f0) / ((now - t0) / 1000));
      return;
    }
    k += 1;
    if (kind === 'zoom') c.dispatchEvent(new WheelEvent('wheel', { ...at, deltaY: (k >> 4) & 1 ? 40 : -40 }));
    else c.dispatchEvent(new PointerEvent('pointermove', { ...at, clientX: x + 150 * Math.cos(k / 10),
                                                           clientY: y + 150 * Math.sin(k / 10) }));
    requestAnimationFrame(step);
  }
  requestAnimationFrame(step);
})"""


def bench_page(browser, source, seconds, map_file=None, shots=None):
    if Path(source).suffix == ".html":                # a page made already
        html, write_seconds = Path(source), float("nan")
    else:
        html = Path("/tmp") / f"lbbc-view-bench-{Path(source).stem}.html"
        t0 = time.perf_counter()
        write_view(source, html, map_file)
        write_seconds = time.perf_counter() - t0
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    t0 = time.perf_counter()
    page.goto(html.as_uri())
    page.wait_for_function("lbbc.ready || lbbc.error", timeout=120_000)
    open_seconds = time.perf_counter() - t0
    kind, shape, robots, steps = page.evaluate("[lbbc.kind, lbbc.shape, lbbc.positions.length, "
                                               "lbbc.steps]")
    row = {"input": Path(source).name, "kind": kind, "shape": shape, "robots": robots,
           "steps": steps, "page_mb": round(html.stat().st_size / 1e6, 2),
           "write_s": round(write_seconds, 2), "open_s": round(open_seconds, 2)}
    if robots:
        speed = next(v for v in (100, 50, 20, 10, 5, 2, 1)     # still playing at the end
                     if v * seconds <= row["steps"] or v == 1)
        page.evaluate(f"document.querySelector('#lbbc-speed').value = '{speed}';"
                      "document.querySelector('#lbbc-speed').dispatchEvent(new Event('change'));"
                      "lbbc.setStep(0); lbbc.play()")
        row["speed"] = speed
        f0, t0 = page.evaluate("lbbc.frames"), time.perf_counter()
        page.wait_for_timeout(1000 * seconds)
        row["play_fps"] = round((page.evaluate("lbbc.frames") - f0) / (time.perf_counter() - t0), 1)
        page.evaluate("lbbc.pause()")
    for kind in ("pan", "zoom"):
        row[f"{kind}_fps"] = round(page.evaluate(IN_PAGE, [kind, 1000 * seconds]), 1)
    box = page.locator("#lbbc-canvas").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    row["errors"] = errors
    if shots:                                     # half way, robot 0 picked, the mouse on a cell
        page.click("#lbbc-fit")
        page.evaluate("lbbc.setStep(Math.floor(lbbc.steps / 2)); lbbc.select(0)")
        page.mouse.move(cx + 40, cy + 30)
        page.wait_for_timeout(200)
        shot = Path(shots) / f"view-{Path(source).stem.removeprefix('lbbc-view-bench-')}.png"
        page.screenshot(path=str(shot))
        row["screenshot"] = str(shot)
    page.close()
    return row


def big_team(n, steps, out):
    """A team of ``n`` robots for ``steps`` steps on random512-20-0 (64 shared goals, PIBT
    alone), as a page written to ``out``; the plan's seconds."""
    import numpy as np

    import lbbc_taichi as lt
    from lbbc_taichi.files import write_text
    from lbbc_taichi.view import page_html, team_page

    scene = lt.load_scene(ROOT / "tests" / "data" / "movingai" / "random512-20-0.map")
    cells = np.unique(np.asarray(lt.random_free_cells(scene, 2 * n, seed=1)), axis=0)
    np.random.default_rng(0).shuffle(cells)
    goals = cells[n:n + 64][np.arange(n) % 64]
    t0 = time.perf_counter()
    r = lt.plan_together(scene, cells[:n], goals, max_steps=steps, patience=steps,
                         complete=False)
    seconds = time.perf_counter() - t0
    write_text(out, page_html(team_page(scene, r, f"{n} robots, {steps} steps")))
    return seconds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("inputs", nargs="*")
    ap.add_argument("--big-team", type=int, nargs=2, metavar=("N", "STEPS"), default=None,
                    help="also a page of N robots planned for STEPS steps on random512-20-0")
    ap.add_argument("--map", default=None)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--out", default=None, help="a .md to write (and .json beside it)")
    ap.add_argument("--shots", default=None, metavar="DIR",
                    help="a screenshot of each page (half way, robot 0 selected) in DIR")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    rows = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        for source in args.inputs:
            rows.append(bench_page(browser, source, args.seconds, args.map, args.shots))
            print(json.dumps(rows[-1]), flush=True)
        if args.big_team:
            n, steps = args.big_team
            html = Path("/tmp") / f"lbbc-view-bench-team-{n}x{steps}.html"
            plan_seconds = big_team(n, steps, html)
            rows.append(bench_page(browser, html, args.seconds, shots=args.shots)
                        | {"plan_s": round(plan_seconds, 1)})
            print(json.dumps(rows[-1]), flush=True)
        version = browser.version
        browser.close()
    if args.out:
        out = Path(args.out)
        head = ["input", "kind", "shape", "robots", "steps", "page_mb", "write_s", "open_s",
                "play_fps", "pan_fps", "zoom_fps"]
        lines = [f"# lbbc view: page size and frame rate (Chromium {version}, headless)", "",
                 f"`python bench/view.py {' '.join(sys.argv[1:])}`", "",
                 "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(str(r.get(k, "-")) for k in head) + " |" for r in rows]
        out.write_text("\n".join(lines) + "\n")
        out.with_suffix(".json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

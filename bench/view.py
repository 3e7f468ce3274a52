"""How big `lbbc view`'s pages are and how fast they draw, in headless Chromium.

For each input (an output of `lbbc team`, `lifelong` or `plan --json`, or a saved field), the
page is written and opened in the system's Chromium through Playwright (a window of 1280 x
800 CSS pixels), then:
- play: the robots played for `--seconds` at 50 steps a second, frames counted (what
  ``window.lbbc.frames`` says, one per canvas redraw) and divided by the wall seconds;
- pan: the map dragged in a circle for `--seconds`, one mouse move a frame, frames counted;
- zoom: wheel events, one a frame, for `--seconds`.

    python bench/view.py INPUT [INPUT ...] [--seconds 5] [--out bench/results/view.md]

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


def measure(page, seconds, action):
    """Frames a second while ``action(k)`` runs once a frame for ``seconds``."""
    f0 = page.evaluate("lbbc.frames")
    t0 = time.perf_counter()
    k = 0
    while time.perf_counter() - t0 < seconds:
        action(k)
        page.evaluate("new Promise(r => requestAnimationFrame(() => r()))")
        k += 1
    return (page.evaluate("lbbc.frames") - f0) / (time.perf_counter() - t0)


def bench_page(browser, source, seconds, map_file=None):
    import math

    html = Path("/tmp") / f"lbbc-view-bench-{Path(source).stem}.html"
    t0 = time.perf_counter()
    data = write_view(source, html, map_file)
    write_seconds = time.perf_counter() - t0
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    t0 = time.perf_counter()
    page.goto(html.as_uri())
    page.wait_for_function("lbbc.ready || lbbc.error", timeout=120_000)
    open_seconds = time.perf_counter() - t0
    row = {"input": Path(source).name, "kind": data["kind"], "shape": data["shape"],
           "robots": data["fleet"]["n"] if data["fleet"] else 0,
           "steps": data["fleet"]["steps"] if data["fleet"] else 0,
           "page_mb": round(html.stat().st_size / 1e6, 2),
           "write_s": round(write_seconds, 2), "open_s": round(open_seconds, 2)}
    if data["fleet"]:
        page.evaluate("document.querySelector('#lbbc-speed').value = '50';"
                      "document.querySelector('#lbbc-speed').dispatchEvent(new Event('change'));"
                      "lbbc.setStep(0); lbbc.play()")
        f0, t0 = page.evaluate("lbbc.frames"), time.perf_counter()
        page.wait_for_timeout(1000 * seconds)
        row["play_fps"] = round((page.evaluate("lbbc.frames") - f0) / (time.perf_counter() - t0), 1)
        page.evaluate("lbbc.pause()")
    box = page.locator("#lbbc-canvas").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    row["pan_fps"] = round(measure(page, seconds, lambda k: page.mouse.move(
        cx + 150 * math.cos(k / 10), cy + 150 * math.sin(k / 10))), 1)
    page.mouse.up()
    row["zoom_fps"] = round(measure(page, seconds, lambda k: page.mouse.wheel(
        0, 60 if (k // 20) % 2 else -60)), 1)
    row["errors"] = errors
    page.close()
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("inputs", nargs="+")
    ap.add_argument("--map", default=None)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--out", default=None, help="a .md to write (and .json beside it)")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    rows = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        for source in args.inputs:
            rows.append(bench_page(browser, source, args.seconds, args.map))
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

"""``lbbc view``: the page's data against the plans it shows, its errors, and the page itself
driven in a real browser (Chromium, headless, through Playwright).

The browser tests read the page's state (``window.lbbc``), move its controls as a user does
(the slider, play, a click on a robot, the mouse over a cell) and compare what it then shows
with the plan, the field and the map's metres computed here.  Any JavaScript error in the
console fails them.  Without Chromium or Playwright they skip, saying which is missing.
"""

import io
import json
import shutil

import numpy as np
import pytest
from conftest import MAPS, ROS_YAML, SCENES

from lbbc_taichi.cli import main
from lbbc_taichi.errors import LbbcError
from lbbc_taichi.view import decode_steps, encode_steps, log_w, read_input

RANDOM_MAP, RANDOM_SCEN = MAPS["random"]
#: Headless as root, and quiet on a closed network (no background connections, no updates).
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]


def test_steps_round_trip_and_refuse_what_they_are_not():
    rng = np.random.default_rng(3)
    start = rng.integers(0, 500, size=(1, 40, 2))
    walk = np.cumsum(np.concatenate([start, rng.integers(-1, 2, size=(300, 40, 2))]), axis=0)
    walk = np.abs(walk)
    got = decode_steps(json.loads(json.dumps(encode_steps(walk))))
    assert got.dtype == np.int64 and np.array_equal(got, walk)
    assert np.array_equal(decode_steps(encode_steps(np.zeros((0, 3, 2)))), np.zeros((0, 3, 2)))
    bad = encode_steps(walk) | {"data": "AAAA"}
    with pytest.raises(LbbcError, match="not the robots' steps"):
        decode_steps(bad)
    with pytest.raises(LbbcError, match="int16"):
        encode_steps(np.full((1, 1, 2), 40_000))


def _team(tmp_path, capsys, agents=24):
    out = tmp_path / "team.json"
    assert main(["team", str(RANDOM_MAP), str(RANDOM_SCEN), "--agents", str(agents), "--json",
                 "--quiet", "--out", str(tmp_path / "result.txt")]) == 0
    out.write_text(capsys.readouterr().out)
    return out, json.loads(out.read_text())


def test_team_output_carries_its_map_and_steps_and_the_page_reads_them(tmp_path, capsys):
    out, data = _team(tmp_path, capsys)
    paths = decode_steps(data["paths"])
    from lbbc_taichi.agents.plan_file import read_plan

    _, starts, goals, steps, _ = read_plan(tmp_path / "result.txt")   # the result file: to makespan
    assert np.array_equal(paths[:len(steps)], steps) and (paths[len(steps):] == goals).all()
    assert data["map"]["file"] == str(RANDOM_MAP.resolve()) and data["map"]["shape"] == [32, 32]
    page = read_input(out)
    assert page["kind"] == "team" and page["fleet"]["n"] == 24
    assert np.array_equal(decode_steps(page["fleet"]["paths"]), paths)
    rows = page["fleet"]["table"]["rows"]
    for i, row in enumerate(rows):                # the waits: steps standing still before arrival
        still = (np.diff(paths[:, i], axis=0) == 0).all(axis=1)[:data["robots"][i]["arrival"]]
        assert row[:4] == [i, data["robots"][i]["status"], data["robots"][i]["arrival"],
                           int(still.sum())]


def test_run_folder_page_walks_its_robots_over_its_field(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(SCENES / "maze.toml"), "--size", "48", "--swarm", "0", "--out",
                 str(out), "--quiet", "--smooth"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    page = read_input(out)
    rows = summary["controllers"]["lbbc"]["agents"]
    assert page["kind"] == "plan" and page["fleet"]["n"] == len(rows) > 0
    steps = decode_steps(page["fleet"]["paths"])
    for i, row in enumerate(rows):                     # each along its walk, then at its end
        walk = np.array(row["path"])
        assert np.array_equal(steps[:len(walk), i], walk) and (steps[len(walk):, i] == walk[-1]).all()
    assert [layer["name"] for layer in page["layers"]] == ["grid walk", "streamline"]
    assert page["field"]["label"].startswith("log w") and page["shape"] == summary["shape"]


def test_view_refuses_bad_input_in_one_line_and_writes_nothing(tmp_path, capsys):
    out, data = _team(tmp_path, capsys)
    page = tmp_path / "view.html"
    assert main(["solve", str(SCENES / "fig3a.toml"), "--size", "32", "--json"]) == 0
    other = tmp_path / "solve.json"
    other.write_text(capsys.readouterr().out)
    cut = tmp_path / "cut.json"
    cut.write_text(out.read_text()[:len(out.read_text()) // 2])
    npz = tmp_path / "f.npz"
    assert main(["solve", str(SCENES / "fig3a.toml"), "--size", "32", "--save", str(npz),
                 "--quiet"]) == 0
    short = tmp_path / "short.npz"
    short.write_bytes(npz.read_bytes()[:300])
    capsys.readouterr()
    cases = [
        ([str(other)], "a JSON of another kind"),
        ([str(cut)], "not JSON (truncated)"),
        ([str(short)], "not a saved field"),
        ([str(tmp_path / "result.txt"), "--map", str(MAPS["maze"][0])], "result.txt"),
        ([str(tmp_path / "nothing.json")], "no such file"),
        ([str(tmp_path / "result.txt")], "expected --map MAP"),     # its map_file not beside it
    ]
    for argv, why in cases:
        assert main(["view", *argv, "--out", str(page)]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and why in err and "Traceback" not in err, (argv, err)
        assert not page.exists()


# -- in a real browser ------------------------------------------------------------------------

def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium on this machine (apt-get install chromium)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def open_page(browser):
    """``open(path) -> page`` once ``window.lbbc.ready``; fails the test on any console error
    or uncaught exception."""
    pages, errors, network = [], [], []

    def open_(path):
        page = browser.new_page(viewport={"width": 1100, "height": 760})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: None if r.url.startswith(("file:", "data:", "blob:"))
                else network.append(r.url))             # offline: the page asks for nothing
        page.goto(path.resolve().as_uri())
        page.wait_for_function("window.lbbc && (window.lbbc.ready || window.lbbc.error)",
                               timeout=30_000)
        assert page.evaluate("window.lbbc.error") is None
        pages.append(page)
        return page

    yield open_
    for page in pages:
        page.close()
    assert errors == [] and network == []


def _not_blank(page):
    from PIL import Image

    shot = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
    colours = np.unique(shot.reshape(-1, 3), axis=0)
    assert len(colours) > 20, "the screenshot is nearly blank"
    return shot


def _distinct_colours(page, selector):
    return page.evaluate(f"""(() => {{ const c = document.querySelector({selector!r});
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        const seen = new Set(); for (let k = 0; k < d.length; k += 4)
        seen.add(d[k] << 16 | d[k + 1] << 8 | d[k + 2]); return seen.size; }})()""")


def _hover(page, row, col):
    p = page.evaluate(f"lbbc.cellToClient({row}, {col})")
    page.mouse.move(p["x"], p["y"])
    return page.evaluate("lbbc.hover")


def test_field_page_on_a_ros_map_hovers_cells_in_metres_with_the_fields_value(tmp_path, open_page):
    from lbbc_taichi.fieldio import load_field
    from lbbc_taichi.scene import load_scene

    scene = load_scene(ROS_YAML).with_goal((183, 242))
    npz, page_file = tmp_path / "f.npz", tmp_path / "field.html"
    assert main(["solve", str(ROS_YAML), "--goal", "183", "242", "--save", str(npz),
                 "--quiet"]) == 0
    assert main(["view", str(npz), "--out", str(page_file)]) == 0
    u, meta = load_field(npz, scene)
    page = open_page(page_file)
    assert page.evaluate("[lbbc.kind, lbbc.shape, lbbc.steps]") == ["field", [384, 384], 0]
    value = log_w(u, meta["representation"])
    free = np.argwhere(scene.kind == 0)
    for cell in [(183, 242)] + [tuple(int(v) for v in free[k]) for k in (0, len(free) // 2, -1)]:
        got = _hover(page, *cell)
        x, y = scene.point_of(cell)
        assert (got["row"], got["col"]) == cell
        assert got["x"] == pytest.approx(x, abs=1e-9) and got["y"] == pytest.approx(y, abs=1e-9)
        assert got["value"] == pytest.approx(value[cell], rel=1e-6, abs=1e-6)
        text = page.inner_text("#lbbc-hover")
        assert f"row {cell[0]}, col {cell[1]}" in text and f"x {x:g} m" in text
    r, c = free[len(free) // 2]
    wall = next((r, c + k) for k in range(1, 400) if scene.kind[r, c + k] == 1)  # in view
    assert _hover(page, *wall)["value"] is None
    cell, below = (183, 242), "lbbc.cellToClient(193, 242)"
    p0, q0 = page.evaluate(f"lbbc.cellToClient{cell}"), page.evaluate(below)
    page.mouse.move(p0["x"], p0["y"])                  # zoom in about the mouse: its cell stays
    page.mouse.wheel(0, -300)
    page.wait_for_function(f"lbbc.cellToClient{cell}.y - {below}.y < -1e-9 || "
                           f"{below}.y - {q0['y']} > 1")
    p1, q1 = page.evaluate(f"lbbc.cellToClient{cell}"), page.evaluate(below)
    assert (p1["x"], p1["y"]) == pytest.approx((p0["x"], p0["y"]), abs=1.5)   # whole pixels
    assert q1["y"] - p1["y"] > 1.5 * (q0["y"] - p0["y"])          # ten cells, farther apart
    page.mouse.down()                                  # drag: everything moves with the mouse
    page.mouse.move(p0["x"] + 60, p0["y"] + 40, steps=5)
    page.mouse.up()
    p2 = page.evaluate(f"lbbc.cellToClient{cell}")
    assert (p2["x"] - p1["x"], p2["y"] - p1["y"]) == pytest.approx((60, 40), abs=1e-6)
    assert _hover(page, *cell)["row"] == cell[0]
    assert _distinct_colours(page, "#lbbc-colorbar") > 100         # the colour map, drawn
    assert "wall" in page.inner_text("#lbbc-legend") and "log w" in page.inner_text("#lbbc-colorbar-box")
    shown = _not_blank(page)
    frames = page.evaluate("lbbc.frames")
    page.click("#lbbc-field-toggle")                               # the field hidden
    page.wait_for_function(f"lbbc.frames > {frames}")
    assert (_not_blank(page) != shown).any()


def test_team_page_shows_each_robot_where_the_plan_has_it(tmp_path, capsys, open_page):
    out, data = _team(tmp_path, capsys)
    paths = decode_steps(data["paths"])
    page_file = tmp_path / "team.html"
    assert main(["view", str(out), "--out", str(page_file)]) == 0
    page = open_page(page_file)
    T = paths.shape[0] - 1
    assert page.evaluate("[lbbc.kind, lbbc.steps, lbbc.positions.length]") == ["team", T, 24]
    for t in (0, 1, T // 2, T):
        assert np.array_equal(page.evaluate(f"lbbc.setStep({t}), lbbc.positions"), paths[t])
    half = np.array(page.evaluate("lbbc.setStep(2.5), lbbc.positions"))
    assert np.allclose(half, (paths[2] + paths[3]) / 2)
    page.evaluate("""(() => { const s = document.querySelector('#lbbc-step');
        s.value = '5'; s.dispatchEvent(new Event('input')); })()""")   # the slider
    assert page.evaluate("lbbc.step") == 5
    assert np.array_equal(page.evaluate("lbbc.positions"), paths[5])
    page.evaluate("lbbc.setStep(0)")
    frames = page.evaluate("lbbc.frames")
    page.click("#lbbc-play")
    assert page.evaluate("lbbc.playing")
    page.wait_for_timeout(1000)
    page.click("#lbbc-play")
    played = page.evaluate("[lbbc.playing, lbbc.step, lbbc.frames]")
    assert played[0] is False and 0 < played[1] <= T and played[2] > frames + 5
    t = 3
    page.evaluate(f"lbbc.setStep({t})")
    i = int(np.flatnonzero((paths[t] != paths[0]).any(axis=1))[0])   # a robot that moved
    p = page.evaluate(f"lbbc.cellToClient({paths[t, i, 0]}, {paths[t, i, 1]})")
    page.mouse.click(p["x"], p["y"])
    assert page.evaluate("lbbc.selected") == i
    assert f"robot {i} at ({paths[t, i, 0]}, {paths[t, i, 1]})" in page.inner_text("#lbbc-selected")
    assert page.locator("#lbbc-table tr.selected td").first.inner_text() == str(i)
    page.click("#lbbc-table th:nth-child(3)")                       # sort by arrival
    first = page.locator("#lbbc-table tbody tr").first.locator("td").nth(2).inner_text()
    assert int(first) == min(r["arrival"] for r in data["robots"])
    page.locator("#lbbc-table tbody tr").nth(1).click()
    assert page.evaluate("lbbc.selected") == int(
        page.locator("#lbbc-table tbody tr").nth(1).locator("td").first.inner_text())
    _not_blank(page)
    assert "robot on its goal" in page.inner_text("#lbbc-legend")


def test_result_file_page_matches_the_result_file(tmp_path, capsys, open_page):
    from lbbc_taichi.agents.plan_file import read_plan

    _team(tmp_path, capsys, agents=12)
    page_file = tmp_path / "result.html"
    assert main(["view", str(tmp_path / "result.txt"), "--map", str(RANDOM_MAP), "--out",
                 str(page_file)]) == 0
    _, _, _, steps, _ = read_plan(tmp_path / "result.txt")
    page = open_page(page_file)
    for t in (0, len(steps) // 3, len(steps) - 1):
        assert np.array_equal(page.evaluate(f"lbbc.setStep({t}), lbbc.positions"), steps[t])


def test_lifelong_page_plays_the_run_and_charts_its_tasks(tmp_path, capsys, open_page):
    out = tmp_path / "lifelong.json"
    assert main(["lifelong", str(RANDOM_MAP), "--agents", "12", "--random-tasks", "60",
                 "--steps", "80", "--json", "--quiet"]) == 0
    out.write_text(capsys.readouterr().out)
    data = json.loads(out.read_text())
    paths = decode_steps(data["paths"])
    page_file = tmp_path / "lifelong.html"
    assert main(["view", str(out), "--out", str(page_file)]) == 0
    page = open_page(page_file)
    assert page.evaluate("[lbbc.kind, lbbc.steps]") == ["lifelong", 80]
    for t in (0, 40, 80):
        assert np.array_equal(page.evaluate(f"lbbc.setStep({t}), lbbc.positions"), paths[t])
    assert page.is_visible("#lbbc-tasks") and _distinct_colours(page, "#lbbc-tasks") > 2
    done = {}
    for _, i, _ in data["finished"]:
        done[i] = done.get(i, 0) + 1
    rows = page.evaluate("Array.from(document.querySelectorAll('#lbbc-table tbody tr'))"
                         ".map(r => [+r.cells[0].textContent, +r.cells[1].textContent])")
    assert sorted(rows) == [[i, done.get(i, 0)] for i in range(12)]
    _not_blank(page)


def test_plan_page_draws_each_kind_of_path_and_walks_its_robots(tmp_path, capsys, open_page):
    out = tmp_path / "plan.json"
    assert main(["plan", str(ROS_YAML), "--goal", "183", "242", "--random-starts", "2",
                 "--smooth", "--shorten", "--json"]) == 0
    out.write_text(capsys.readouterr().out)
    data = json.loads(out.read_text())
    page_file = tmp_path / "plan.html"
    assert main(["view", str(out), "--out", str(page_file)]) == 0
    page = open_page(page_file)
    legend = page.inner_text("#lbbc-legend")
    for name in ("grid walk", "streamline", "taut curve"):
        assert name in legend
    walks = [np.array(a["path"]) for a in data["agents"]]
    steps = page.evaluate("lbbc.steps")
    assert steps == max(len(w) for w in walks) - 1
    for t in (0, 7, steps // 2, steps, steps + 5):        # past the end: the end
        got = page.evaluate(f"lbbc.setStep({t}), lbbc.positions")
        assert got == [w[min(t, steps, len(w) - 1)].tolist() for w in walks]
    frames = page.evaluate("lbbc.frames")
    page.click("#lbbc-layer-0")
    page.wait_for_function(f"lbbc.frames > {frames}")
    _not_blank(page)

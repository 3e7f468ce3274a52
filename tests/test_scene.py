"""Scenes, scene files, scene scripting and map loaders, checked against independent counts."""

import numpy as np
import pytest
from conftest import MAPS, MOVINGAI, ROS_YAML, SCENES

import lbbc_taichi as lt
from lbbc_taichi import FREE, GOAL, WALL, LbbcError, SceneBuilder, load_scenarios, load_scene

SCENE_FILES = sorted(SCENES.glob("*.toml"))


def test_every_scene_file_has_a_header_and_loads_at_three_sizes():
    assert len(SCENE_FILES) >= 7
    for f in SCENE_FILES:
        assert f.read_text().startswith("# "), f"{f.name} must say at its top what it shows"
        for n in (128, 256, 512):
            s = load_scene(f, size=n)
            assert s.shape == (n, n)
            assert s.goal is not None and s.kind[s.goal] == GOAL
            assert len(s.starts) >= 3
            assert all(s.kind[p] == FREE for p in s.starts)
            assert (s.values[s.kind == GOAL] == 0.0).all()


def test_fig3b_wall_reaches_twice_as_far_as_fig3a():
    a, b = (load_scene(SCENES / f"{n}.toml") for n in ("fig3a", "fig3b"))
    row = 13  # the horizontal wall's row
    reach = [np.flatnonzero(s.kind[row, 1:-1] == WALL).max() for s in (a, b)]
    assert reach[1] >= 2 * reach[0] - 2
    assert row > 0 and a.goal == b.goal and a.starts == b.starts


def test_scene_file_and_builder_give_identical_arrays():
    file_scene = load_scene(SCENES / "cluttered.toml", size=256)
    b = (SceneBuilder(128, name="cluttered", wall=1.0, obstacle=0.9, goal_value=0.0)
         .outer_wall(1)
         .circle((30, 30), 8).circle((60, 80), 10).circle((95, 40), 7)
         .rectangle((40, 50), (50, 62)).rectangle((80, 90), (90, 100))
         .polygon([(20, 90), (45, 110), (20, 115)])
         .polygon([(70, 20), (85, 25), (80, 35), (65, 30)])
         .segment((100, 60), (115, 75), thickness=3, role="obstacle")
         .goal((110, 110)).starts([(12, 12), (12, 70), (70, 12)]))
    built = b.build(size=256)
    assert np.array_equal(file_scene.kind, built.kind)
    assert np.array_equal(file_scene.values, built.values)
    assert file_scene.goal == built.goal and file_scene.starts == built.starts
    assert set(np.unique(built.values[built.kind == WALL])) == {0.9, 1.0}


def test_shapes_cover_the_cells_they_name_at_scale_one():
    s = (SceneBuilder(20).rectangle((2, 3), (4, 6)).segment((10, 1), (10, 8))
         .circle((15, 15), 2).build())
    assert (s.kind[2:5, 3:7] == WALL).all() and s.kind[1, 3] == FREE and s.kind[5, 3] == FREE
    assert (s.kind[10, 1:9] == WALL).all() and s.kind[9, 4] == FREE and s.kind[11, 4] == FREE
    assert s.kind[15, 17] == WALL and s.kind[15, 18] == FREE and s.kind[13, 15] == WALL
    assert (s.kind[0] == FREE).all()  # no outer wall unless asked


def test_with_goal_and_with_starts_return_new_scenes():
    s = load_scene(SCENES / "fig3a.toml")
    t = s.with_goal((30, 30)).with_starts([(40, 40)])
    assert s.goal == (110, 20) and t.goal == (30, 30) and t.starts == ((40, 40),)
    assert (t.kind == GOAL).sum() == 1 and t.kind[s.goal] == FREE and s.kind[s.goal] == GOAL
    with pytest.raises(LbbcError, match="goal"):
        s.with_goal((0, 0))
    with pytest.raises(LbbcError, match="outside"):
        s.with_starts([(500, 1)])


def _raw_free_count(path):
    text = path.read_bytes().replace(b"\r", b"").split(b"\n")
    rows = text[4:4 + int(text[1].split()[1])]
    return sum(sum(ch in b".GS" for ch in r) for r in rows), len(rows), len(rows[0])


@pytest.mark.parametrize("name", sorted(MAPS))
def test_movingai_maps_and_scenarios(name):
    map_path, scen_path = MAPS[name]
    s = load_scene(map_path)
    free, h, w = _raw_free_count(map_path)
    assert s.shape == (h, w)
    assert int((s.kind == FREE).sum()) == free
    queries = load_scenarios(scen_path, shape=s.shape)
    assert len(queries) > 10
    for q in queries:
        assert s.kind[q.start] == FREE and s.kind[q.goal] == FREE, q


def test_rmtst01_has_two_unreachable_queries():
    queries = load_scenarios(MAPS["rmtst01"][1])
    odd = [q for q in queries if q.optimal_length == 0 and q.start != q.goal]
    assert len(odd) == 2


def test_ros_map_matches_thresholds_computed_from_the_raw_pgm():
    s = load_scene(ROS_YAML)
    raw = ROS_YAML.with_name("tb3_sandbox.pgm").read_bytes()
    pix = np.frombuffer(raw[-384 * 384:], dtype=np.uint8).reshape(384, 384).astype(float)
    p = (255 - pix) / 255
    assert s.shape == (384, 384)
    assert int((s.kind == FREE).sum()) == int((p < 0.196).sum())
    assert s.meta["resolution"] == 0.05 and s.meta["origin"] == [-10.0, -10.0, 0.0]
    free_unknown = load_scene(ROS_YAML, unknown="free")
    assert int((free_unknown.kind == FREE).sum()) == int((p <= 0.65).sum())


def test_maps_not_in_the_repo_load(tmp_path):
    from PIL import Image

    (tmp_path / "tiny.map").write_bytes(b"type octile\r\nheight 3\r\nwidth 4\r\nmap\r\n..@.\r\nT.S.\r\nWWG.\r\n")
    s = load_scene(tmp_path / "tiny.map")
    assert s.kind.tolist() == [[0, 0, 1, 0], [1, 0, 0, 0], [1, 1, 0, 0]]
    img = np.full((5, 6), 255, dtype=np.uint8)
    img[1:3, 2:4] = 0
    Image.fromarray(img).save(tmp_path / "occ.png")
    s = load_scene(tmp_path / "occ.png")
    assert s.shape == (5, 6) and int((s.kind == WALL).sum()) == 4
    Image.fromarray(255 - img).save(tmp_path / "neg.pgm")
    (tmp_path / "neg.yaml").write_text("image: neg.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n"
                                       "negate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    s = load_scene(tmp_path / "neg.yaml")
    assert int((s.kind == WALL).sum()) == 4


BAD_TOML = {
    "malformed": ("size = [128", "not valid TOML"),
    "unknown key": ("size = 128\ncolour = 1", "colour: unknown key"),
    "wrong type": ("size = 'big'", "size: expected an integer"),
    "outside grid": ("size = 64\ngoal = [70, 3]", "goal: \\[70, 3\\] is outside"),
    "goal on wall": ("size = 64\ngoal = [0, 3]", "goal: \\[0, 3\\] is on a wall"),
    "start on wall": ("size = 64\ngoal = [5, 5]\nstarts = [[0, 1]]", "starts\\[0\\]: \\[0, 1\\] is on a wall"),
    "bad shape": ("size = 64\n[[shapes]]\ntype = 'blob'", "shapes\\[0\\].type"),
    "missing shape key": ("size = 64\n[[shapes]]\ntype = 'circle'\ncenter = [3, 3]", "shapes\\[0\\].radius: missing"),
    "bad temperature": ("size = 64\n[temperatures]\nwall = 'hot'", "temperatures.wall: expected a number"),
    "too big": ("size = 2000000", "size: .* need about"),
}


@pytest.mark.parametrize("case", sorted(BAD_TOML))
def test_bad_scene_files_name_file_key_and_expectation(tmp_path, case):
    text, pattern = BAD_TOML[case]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(LbbcError, match=pattern) as e:
        load_scene(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)


def test_no_goal_where_one_is_needed(tmp_path):
    f = tmp_path / "nogoal.toml"
    f.write_text("size = 32\n")
    with pytest.raises(LbbcError, match="no goal"):
        load_scene(f).require_goal()


BAD_MAPS = {
    "rows disagree": ("x.map", b"type octile\nheight 3\nwidth 4\nmap\n....\n...\n....\n", "line 6: expected 4 characters"),
    "too few rows": ("x.map", b"type octile\nheight 3\nwidth 4\nmap\n....\n", "height 3 but the map has 1 rows"),
    "bad header": ("x.map", b"type octile\nheigth 3\nwidth 4\nmap\n", "line 2"),
    "bad terrain": ("x.map", b"type octile\nheight 1\nwidth 2\nmap\n.?\n", "unknown terrain"),
    "scen fields": ("x.scen", b"version 1\n0\tm.map\t4\t3\t0\t0\t1\n", "line 2: expected 9 fields"),
    "not an image": ("x.png", b"this is not a png", "not a readable image"),
    "yaml missing image": ("x.yaml", b"image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                           b"occupied_thresh: 0.65\nfree_thresh: 0.2\n", "image: 'gone.pgm' does not exist"),
    "yaml missing key": ("x.yaml", b"image: a.pgm\n", "resolution: missing"),
    "unknown suffix": ("x.txt", b"", "unknown file type"),
}


@pytest.mark.parametrize("case", sorted(BAD_MAPS))
def test_bad_maps_name_file_line_and_expectation(tmp_path, case):
    name, data, pattern = BAD_MAPS[case]
    f = tmp_path / name
    f.write_bytes(data)
    with pytest.raises(LbbcError, match=pattern) as e:
        load_scenarios(f) if name.endswith(".scen") else load_scene(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)


def test_unreadable_file(tmp_path):
    with pytest.raises(LbbcError, match="no such file"):
        load_scene(tmp_path / "missing.map")


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    from lbbc_taichi.cli import main

    f = tmp_path / "bad.toml"
    f.write_text("size = 64\ngoal = [0, 3]")
    assert main(["scene", "show", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is on a wall" in err and "Traceback" not in err


def test_cli_scene_show_writes_a_picture(tmp_path, capsys):
    from lbbc_taichi.cli import main

    out = tmp_path / "fig3b.png"
    assert main(["scene", "show", str(SCENES / "fig3b.toml"), "--size", "256", "--out", str(out)]) == 0
    assert "256 rows x 256 cols" in capsys.readouterr().out
    assert out.stat().st_size > 1000 and out.read_bytes()[:4] == b"\x89PNG"


def test_loading_a_1024_map_is_vectorised(tmp_path):
    rng = np.random.default_rng(1)
    grid = np.where(rng.random((1024, 1024)) < 0.2, ord("@"), ord(".")).astype(np.uint8)
    body = b"\n".join(bytes(r) for r in grid)
    (tmp_path / "big.map").write_bytes(b"type octile\nheight 1024\nwidth 1024\nmap\n" + body + b"\n")
    s = load_scene(tmp_path / "big.map")
    assert int((s.kind == WALL).sum()) == int((grid == ord("@")).sum())
    assert MOVINGAI.exists()


def test_clearance_is_the_exact_distance_to_the_real_wall_squares():
    """Each cell centre's clearance against brute force over every wall square (and the
    ring outside the grid); a body's scene measures to the walls it was made from, not to
    its grown ones (before: a walk 0.35 m from a ROS map's walls printed 0.10 m)."""
    from lbbc_taichi.scene.regions import clearance

    rng = np.random.default_rng(5)
    for _ in range(20):
        h, w = (int(v) for v in rng.integers(3, 14, 2))
        kind = (rng.random((h, w)) < 0.3).astype(np.uint8)
        scene = lt.Scene(kind, kind.astype(float))
        squares = np.argwhere(np.pad(kind, 1, constant_values=1)) - 1.0
        centres = np.argwhere(np.ones((h, w), dtype=bool))
        d = np.maximum(np.abs(centres[:, None, :] - squares[None]) - 0.5, 0.0)
        brute = np.sqrt((d ** 2).sum(axis=2)).min(axis=1).reshape(h, w)
        np.testing.assert_allclose(clearance(scene), brute, rtol=0, atol=1e-12)
    room = lt.SceneBuilder(24).outer_wall().build()
    body = room.with_radius(2.5)
    assert (body.kind == lt.WALL).sum() > (room.kind == lt.WALL).sum()
    np.testing.assert_array_equal(clearance(body), clearance(room))
    assert clearance(room)[12, 12] == pytest.approx(10.5)      # 11 cells in, less a half


def test_builder_events_take_the_scene_files_shape_tables():
    """``SceneBuilder.event`` with the scene file's shape table builds the events that
    ``scenes/door.toml`` does, and the ``(kind, args)`` form the same; a bad shape is one
    line naming the key."""
    from_file = load_scene(SCENES / "door.toml")
    door = {"type": "rectangle", "from": [15, 21], "to": [16, 23]}
    for shape in (door, ("rectangle", ((15, 21), (16, 23)))):
        b = (SceneBuilder(32, name="door").outer_wall().goal((5, 5))
             .rectangle((15, 0), (16, 20), role="wall").rectangle((15, 24), (16, 31), role="wall")
             .event(4, "block", shape=shape).event(60, "free", shape=shape))
        built = b.build()
        assert np.array_equal(built.kind, from_file.kind)
        for a, e in zip(built.meta["events"], from_file.meta["events"]):
            assert (a["step"], a["action"]) == (e["step"], e["action"])
            assert np.array_equal(a["cells"], e["cells"])
    for bad, match in (({"type": "blob"}, "shape.type: expected one of"),
                       ({"type": "rectangle", "from": [1, 1]}, "shape.to: missing"),
                       ("rect", "shape: expected")):
        with pytest.raises(LbbcError, match=match):
            SceneBuilder(32).event(1, "block", shape=bad)

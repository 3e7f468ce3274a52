"""Property tests: whatever a scene dict or map text holds, only LbbcError escapes."""

import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lbbc_taichi import LbbcError, load_scene

scalars = st.one_of(st.integers(-5, 300), st.floats(allow_nan=True), st.text(max_size=5), st.booleans())
cells = st.lists(st.integers(-10, 140), min_size=0, max_size=3)
shape = st.fixed_dictionaries({"type": st.sampled_from(["rectangle", "segment", "circle", "polygon", "x"])},
                              optional={"from": cells, "to": cells, "center": cells, "radius": scalars,
                                        "thickness": scalars, "points": st.lists(cells, max_size=4),
                                        "role": st.sampled_from(["wall", "obstacle", "lava"])})
scene_dict = st.fixed_dictionaries({}, optional={
    "size": st.one_of(st.integers(-3, 200), st.lists(st.integers(-3, 150), max_size=3), scalars),
    "outer_wall": scalars, "goal": cells, "goal_size": scalars, "starts": st.lists(cells, max_size=3),
    "name": scalars, "temperatures": st.dictionaries(st.sampled_from(["wall", "goal", "hot"]), scalars),
    "shapes": st.lists(shape, max_size=3), "extra": scalars})


def _toml(d):
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if v != v else repr(v).replace("inf", "inf")
        if isinstance(v, str):
            return '"' + v.encode("unicode_escape").decode().replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + "}"
        return str(v)
    return "\n".join(f"{k} = {val(v)}" for k, v in d.items())


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scene_dict)
def test_random_scene_dicts_only_raise_lbbc_error(tmp_path_factory, d):
    f = tmp_path_factory.mktemp("s") / "s.toml"
    f.write_text(_toml(d))
    try:
        tomllib.loads(f.read_text())
        toml = True
    except tomllib.TOMLDecodeError:
        toml = False
    try:
        scene = load_scene(f)
    except LbbcError as e:
        assert "\n" not in str(e) and f.name in str(e)       # one line naming the file
    else:
        assert toml                                      # what is not TOML never loads
        assert scene.kind.shape == scene.values.shape and scene.kind.size >= 1


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200), st.sampled_from([".map", ".png", ".pgm", ".yaml", ".toml"]))
def test_random_map_bytes_only_raise_lbbc_error(tmp_path_factory, data, suffix):
    f = tmp_path_factory.mktemp("m") / f"m{suffix}"
    f.write_bytes(data)
    try:
        load_scene(f)
    except LbbcError:
        pass


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(1, 6), st.integers(1, 6), st.text(alphabet=".@GSTOW?x\n\r", max_size=60))
def test_random_map_text_only_raises_lbbc_error(tmp_path_factory, h, w, body):
    f = tmp_path_factory.mktemp("t") / "t.map"
    f.write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n{body}")
    try:
        s = load_scene(f)
        assert s.shape == (h, w)
    except LbbcError:
        pass

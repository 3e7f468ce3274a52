"""Random command lines over every subcommand: exit code 0 or 2, never a traceback.

The options come from the parser itself, their values from a pool of good and bad
ones (files that exist, do not, or hold the wrong thing; numbers in and out of range).
A few hundred cases run in CI; ``-m slow`` runs 10,000.
"""

import argparse
import contextlib
import itertools

import pytest
from conftest import MAPS, ROS_YAML, SCENES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lbbc_taichi import init
from lbbc_taichi.cli import build_parser, main

PARSER = build_parser()
SUB = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction))
#: Weights: commands that do real work when their options happen to be valid come rarely.
COMMANDS = ["solve"] * 4 + ["plan"] * 4 + ["run"] * 2 + ["scenarios"] * 3 + ["valid"] * 3 + \
           ["scan"] * 2 + ["scene"] * 2 + ["team"] * 2 + ["view"] * 2 + ["backends", "bench", "demo", "suite"]
NUMBERS = ["-1", "0", "1", "2", "3", "5", "16", "33", "1.5", "1.9", "2.5", "-0.5", "1e-8", "nan",
           "inf", "1e400", str(2**64), "abc", "", "1:2", "9:3", "0:40", "1.80:1.98:0.01"]
WORDS = ["log", "temperature", "complement", "polar", "direct", "sor", "4egsor", "jacobi", "gs",
         "multigrid", "lbbc", "lbbc-paper", "descent", "cpu", "cuda", "tpu", "f64", "f32", "auto"]
UNIT = ["/proc/lbbc/nope", "."]
COUNTER = itertools.count()


def _pools(tmp):
    small = tmp / "small.toml"
    if not small.exists():
        small.write_text("size = 16\ngoal = [12, 12]\nstarts = [[2, 2], [3, 12]]\n"
                         "[[shapes]]\ntype = 'segment'\nfrom = [7, 0]\nto = [7, 9]\n")
        (tmp / "junk.npz").write_bytes(b"junk")
        (tmp / "junk.toml").write_text("size = [")
        (tmp / "starts.csv").write_text("2,2\n3,12\n")
    files = [str(small), str(small), str(MAPS["random"][0]), str(ROS_YAML), str(tmp / "junk.toml"),
             str(tmp / "missing.map"), str(SCENES / "fig3a.toml"), str(tmp / "junk.npz"),
             str(tmp / "starts.csv"), str(MAPS["random"][1]), str(MAPS["rmtst01"][1])]
    return files


def _argv(draw, tmp):
    files = _pools(tmp)
    command = draw(st.sampled_from(COMMANDS))
    parser = SUB.choices[command]
    argv = [command]
    if command in ("solve", "plan", "run", "valid", "scan"):
        argv.append(draw(st.sampled_from(files)))
    elif command == "scene":
        argv += [draw(st.sampled_from(["show", "show", "draw"])), draw(st.sampled_from(files))]
    elif command == "team":
        argv += [draw(st.sampled_from([str(MAPS["random"][0]), str(MAPS["random"][0]), files[5]])),
                 draw(st.sampled_from([str(MAPS["random"][1]), str(MAPS["random"][1]),
                                       str(MAPS["rmtst01"][1]), files[4]]))]
    elif command == "suite":                          # files that are no suite: fails early
        argv.append(draw(st.sampled_from([files[0], files[4], files[5]])))
    elif command == "scenarios":
        argv += [draw(st.sampled_from([str(MAPS["random"][0]), str(MAPS["rmtst01"][0]), files[5]])),
                 draw(st.sampled_from([str(MAPS["random"][1]), str(MAPS["rmtst01"][1]), files[4]]))]
    options = [a for a in parser._actions if a.option_strings and a.dest != "help"]
    for action in draw(st.lists(st.sampled_from(options), max_size=4)) if options else []:
        argv.append(action.option_strings[0])
        count = {None: 1, 0: 0, "+": draw(st.integers(1, 2))}.get(action.nargs, action.nargs)
        for _ in range(count if isinstance(count, int) else 1):
            if action.dest in ("out", "save", "plot", "gif"):
                ext = ".gif" if action.dest == "gif" else ".png"
                argv.append(draw(st.sampled_from(UNIT + [str(tmp / f"o{next(COUNTER)}{ext}")])))
            elif action.dest in ("field", "starts", "scen"):
                argv.append(draw(st.sampled_from(files)))
            elif action.dest == "precision":
                argv.append(draw(st.sampled_from(["f64", "f64", "f64", "f32", "f16"])))
            elif action.dest in ("archs", "arch"):
                argv.append(draw(st.sampled_from(["cpu", "cpu", "cuda", "tpu"])))
            else:
                argv.append(draw(st.sampled_from(NUMBERS + WORDS)))
    if command == "bench" and "--sizes" not in argv:
        argv += ["--sizes", "8", "--methods", "sor", "--repeats", "1", "--quiet",
                 "--out", str(tmp / "bench")]
    if command == "demo":
        argv += ["--out", UNIT[0]]                   # fails at its first file: the demo is long
    if command == "run" and "--swarm" not in argv:
        argv += ["--swarm", "0"]
    return argv


def _check(argv, capsys, tmp):
    """Run ``argv`` in ``tmp``: an output named "." lands there, not in the checkout."""
    try:
        with contextlib.chdir(tmp):
            code = main(argv)
    finally:
        init("cpu", "f64")
    err = capsys.readouterr().err
    assert code in (0, 2), (argv, code, err[-300:])
    assert "Traceback" not in err, (argv, err[-500:])
    if code == 2:
        assert len(err.strip().splitlines()) == 1, (argv, err)


@settings(max_examples=200, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.data())
def test_random_command_lines(tmp_path_factory, capsys, data):
    tmp = tmp_path_factory.getbasetemp() / "fuzz"
    tmp.mkdir(exist_ok=True)
    _check(data.draw(st.composite(lambda draw: _argv(draw, tmp))()), capsys, tmp)


@pytest.mark.slow
@settings(max_examples=10_000, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.data())
def test_ten_thousand_random_command_lines(tmp_path_factory, capsys, data):
    tmp = tmp_path_factory.getbasetemp() / "fuzz-slow"
    tmp.mkdir(exist_ok=True)
    _check(data.draw(st.composite(lambda draw: _argv(draw, tmp))()), capsys, tmp)

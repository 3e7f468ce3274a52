"""lbbc: plan paths for mobile robots on grid maps with harmonic fields (LBBC, 4EGSOR).

One module per subcommand, each with ``add_args`` and ``run``.  A user's mistake --
a bad argument or an :class:`LbbcError` -- prints one line and exits with code 2.
"""

import argparse
import os
import sys
import warnings

from ..version import __version__
from ..errors import LbbcError, LbbcWarning
from . import (backends_cmd, bench_cmd, check_plan_cmd, demo_cmd, lifelong_cmd, plan_cmd,
               prepare_cmd, run_cmd, scan_cmd, scenarios_cmd, scene_cmd, solve_cmd, suite_cmd,
               team_cmd, valid_cmd, view_cmd)
from .common import resolve_stencil

COMMANDS = {
    "demo": demo_cmd,
    "run": run_cmd,
    "backends": backends_cmd,
    "scene": scene_cmd,
    "solve": solve_cmd,
    "prepare": prepare_cmd,
    "plan": plan_cmd,
    "scenarios": scenarios_cmd,
    "valid": valid_cmd,
    "suite": suite_cmd,
    "team": team_cmd,
    "check-plan": check_plan_cmd,
    "lifelong": lifelong_cmd,
    "scan": scan_cmd,
    "bench": bench_cmd,
    "view": view_cmd,
}


class UsageError(Exception):
    """A bad command line: its one-line message."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block) and exit code 2."""

    def error(self, message):
        raise UsageError(f"{self.prog}: error: {message}")


def build_parser():
    parser = Parser(prog="lbbc", description=__doc__.splitlines()[0].split(": ", 1)[1])
    parser.add_argument("--version", action="version", version=f"lbbc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, module in COMMANDS.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_args(p)
        p.set_defaults(handler=module.run)
    return parser


def _one_line(command):
    """A ``showwarning`` that prints a warning as one line on stderr."""
    def show(message, category, *_, **__):
        if issubclass(category, LbbcWarning):
            print(f"lbbc {command}: warning: {message}", file=sys.stderr)
    return show


def main(argv=None):
    """Run ``lbbc`` with ``argv`` (default: the command line); returns the exit code:
    0 done, 2 a user's mistake (one line on stderr), 130 interrupted."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(e, file=sys.stderr)
        return 2
    except SystemExit as e:                          # --help, --version
        return e.code if isinstance(e.code, int) else 0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", LbbcWarning)
            warnings.showwarning = _one_line(args.command)
            resolve_stencil(args)
            code = args.handler(args) or 0
        sys.stdout.flush()
        return code
    except LbbcError as e:
        print(f"lbbc {args.command}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:                          # the reader (| head) stopped reading
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"lbbc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

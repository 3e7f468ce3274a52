"""The ``lbbc`` command: one module per subcommand, each with ``add_args`` and ``run``.

A user's mistake (:class:`LbbcError`) prints one line and exits with code 2.
"""

import argparse
import sys

from .. import __version__
from ..errors import LbbcError
from . import (backends_cmd, bench_cmd, demo_cmd, plan_cmd, run_cmd, scan_cmd, scenarios_cmd,
               scene_cmd, solve_cmd, valid_cmd)

COMMANDS = {
    "demo": demo_cmd,
    "run": run_cmd,
    "backends": backends_cmd,
    "scene": scene_cmd,
    "solve": solve_cmd,
    "plan": plan_cmd,
    "scenarios": scenarios_cmd,
    "valid": valid_cmd,
    "scan": scan_cmd,
    "bench": bench_cmd,
}


def build_parser():
    parser = argparse.ArgumentParser(prog="lbbc", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"lbbc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module in COMMANDS.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_args(p)
        p.set_defaults(handler=module.run)
    return parser


def main(argv=None):
    """Run ``lbbc`` with ``argv`` (default: the command line); returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args) or 0
    except LbbcError as e:
        print(f"lbbc {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lbbc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

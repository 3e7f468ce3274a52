"""``lbbc backends``: which Taichi archs work here, and whether they have float64."""

from ..backend import ARCHS, probe
from .common import add_json_arg, emit

HELP = "list Taichi backends: available here? float64?"


def add_args(p):
    add_json_arg(p)


def run(args):
    rows = [probe(a) for a in ARCHS]
    lines = [f"{'arch':8} {'available':10} {'f64':5} note"]
    for r in rows:
        lines.append(f"{r['arch']:8} {'yes' if r['available'] else 'no':10} "
                     f"{'yes' if r['f64'] else 'no':5} {r['reason']}")
    emit(args, rows, "\n".join(lines))

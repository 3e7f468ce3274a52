"""``lbbc backends``: which Taichi archs work here, whether they have float64, and which of
the project's methods run there."""

from ..backend import ARCHS, probe
from .common import add_json_arg, emit

HELP = "list Taichi backends: available here? float64? the direct method? smooth curves?"


def add_args(p):
    add_json_arg(p)


def run(args):
    rows = [dict(probe(a)) for a in ARCHS]          # probe's answers are cached: copies
    for r in rows:                # the direct method: one thread per goal on the CPU, level-
        ok = r["available"]       # scheduled triangular solves elsewhere; curves need f64
        r["direct"] = ("serial" if r["arch"] == "cpu" else "level-scheduled") if ok else None
        r["smooth_curves"] = bool(ok and r["f64"])
    lines = [f"{'arch':8} {'available':10} {'f64':5} {'direct':16} {'curves':7} note"]
    for r in rows:
        lines.append(f"{r['arch']:8} {'yes' if r['available'] else 'no':10} "
                     f"{'yes' if r['f64'] else 'no':5} {r['direct'] or 'no':16} "
                     f"{'yes' if r['smooth_curves'] else 'no':7} {r['reason']}")
    emit(args, rows, "\n".join(lines))

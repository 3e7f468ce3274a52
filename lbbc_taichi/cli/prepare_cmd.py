"""``lbbc prepare MAP --out PLANNER``: set a map up once and save it (:class:`..Planner`)."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_representation_arg,
                     add_scene_args, emit, load, out_file, representation)

HELP = "set a map up once (its factorization) and save it for --planner"


def add_args(p):
    add_scene_args(p)
    p.add_argument("--out", required=True, metavar="FILE", type=out_file(".npz"),
                   help="the planner file to write (.npz; written whole or not at all)")
    add_method_arg(p)
    add_representation_arg(p)
    add_backend_args(p)
    add_json_arg(p)


def run(args):
    import resource
    import sys
    import time
    from pathlib import Path

    import numpy as np

    from ..scene import WALL

    from .. import backend
    from ..errors import LbbcError
    from ..planner import Planner

    if args.planner:
        raise LbbcError("--planner: prepare makes a planner; expected no --planner with it")
    scene = load(args)
    backend.init(args.arch, args.precision)
    from ..solvers import direct

    cells = int(np.count_nonzero(scene.kind != WALL))
    estimate = direct.estimate_bytes(cells)
    print(f"lbbc prepare: {scene.name}: {cells:,} cells; a factorization may take up to "
          f"{estimate / 2**20:,.0f} MiB (estimated)", file=sys.stderr)
    t0 = time.perf_counter()
    planner = Planner(scene, args.method, representation(args))
    seconds = time.perf_counter() - t0
    path = planner.save(args.out)
    f = planner.factor
    info = {"map": scene.name, "shape": list(scene.shape), "method": planner.resolved_method,
            "representation": planner.representation, "out": str(path),
            "setup_seconds": seconds, "file_bytes": Path(path).stat().st_size,
            "factor_cells": f.n if f else None, "factor_entries": f.nnz if f else None,
            "factor_bytes": f.nbytes if f else None, "estimated_bytes": estimate,
            "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "note": planner.note}
    what = (f"factor of {f.n:,} cells, {f.nnz:,} entries, {f.nbytes / 2**20:.0f} MiB"
            if f else "no set-up to save for this method")
    emit(args, info, f"{scene.name}: {planner.resolved_method} ({planner.representation}): "
                     f"{what}, in {seconds:.2f} s; saved to {path} "
                     f"({info['file_bytes'] / 2**20:.1f} MiB); peak memory "
                     f"{info['peak_rss_bytes'] / 2**20:,.0f} MiB")
    return 0

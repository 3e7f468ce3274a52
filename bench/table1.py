"""Table I and Fig. 2: the same code as ``lbbc bench``, with the recorded defaults.

    python bench/table1.py [--arch cpu vulkan] [--sizes 128 256 512] [--out DIR] ...

Any ``lbbc bench`` option is accepted; the defaults here are the paper's three sizes and
``--out bench/results/table1-ARCH`` per arch.  See ``lbbc bench --help``.
"""

import sys
from pathlib import Path

from lbbc_taichi.cli import main

if __name__ == "__main__":
    args = sys.argv[1:]
    if "--sizes" not in args:
        args += ["--sizes", "128", "256", "512"]
    if "--out" not in args:
        archs = args[args.index("--arch") + 1:] if "--arch" in args else ["cpu"]
        archs = [a for a in archs[: next((k for k, a in enumerate(archs) if a.startswith("-")),
                                         len(archs))]]
        args += ["--out", str(Path(__file__).parent / "results" / f"table1-{'-'.join(archs)}")]
    sys.exit(main(["bench", *args]))

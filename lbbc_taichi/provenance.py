"""What made a result: a digest of this package's source.

``__version__`` names a release and stayed the same across many changes that changed
results (a solver's default, a file's layout).  :func:`code_digest` changes with any change
to a source file of the package, so that a planner file or a suite row made by other code
is never taken for what this code makes: every planner file and saved field holds it, and
so does every suite task's digest.
"""

import functools
import hashlib
from pathlib import Path

#: The package's folder, whose ``.py`` files the digest covers.
PACKAGE = Path(__file__).resolve().parent


@functools.cache
def code_digest():
    """A hex digest (16 characters) of every ``.py`` file of the package: their paths
    relative to it and their bytes, in sorted order."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        h.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()[:16]

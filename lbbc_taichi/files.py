"""Writing outputs whole or not at all: a temporary name in the same folder, then a rename."""

import contextlib
import os
import tempfile
from pathlib import Path

from .errors import LbbcError


@contextlib.contextmanager
def atomic_path(dest):
    """Yield a temporary path beside ``dest``; rename it to ``dest`` only if the block succeeds."""
    dest = Path(dest)
    if dest.is_dir() or not dest.name:
        raise LbbcError(f"{dest}: is a folder; expected a file name to write")
    folder = dest.parent if str(dest.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=dest.suffix, dir=folder)
    except OSError as e:
        raise LbbcError(f"{dest}: cannot write here ({e.strerror})") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~umask)          # as open() would make it, not mkstemp's 0600
        try:
            os.replace(tmp, dest)
        except OSError as e:
            raise LbbcError(f"{dest}: cannot write here ({e.strerror})") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(dest, text):
    with atomic_path(dest) as tmp:
        Path(tmp).write_text(text)


def strict(data):
    """``data`` as plain JSON values: numpy scalars and arrays as numbers and lists, NaN and
    infinities as ``None`` (JSON has neither)."""
    import math

    import numpy as np

    if isinstance(data, dict):
        return {str(k): strict(v) for k, v in data.items()}
    if isinstance(data, (list, tuple, np.ndarray)):
        return [strict(v) for v in (data.tolist() if isinstance(data, np.ndarray) else data)]
    if isinstance(data, np.generic):
        data = data.item()
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def json_text(data, indent=1):
    """Strict JSON (:func:`strict`; ``allow_nan=False``): what every JSON output writes."""
    import json

    return json.dumps(strict(data), indent=indent, allow_nan=False)

"""Saved fields: ``.npz`` with the field, the scene's arrays and the solve metadata.

Loading never unpickles (``allow_pickle=False``) and refuses a field whose scene
arrays differ from the scene it is meant for.
"""

import json
import os
import zipfile
import zlib

import numpy as np

from .errors import LbbcError
from .files import atomic_path, json_text
from .provenance import code_digest
from .representation import REPRESENTATIONS
from .scene.model import map_record

META_KEYS = ("iterations", "converged", "max_change", "omega", "method", "arch",
             "precision", "seconds", "compile_seconds", "tol", "criterion", "residual")


def save_field(path, scene, result):
    """Write ``result.u`` with ``scene``'s kind/values and the solve metadata to ``path``
    (whole or not at all).

    Examples
    --------
    >>> import os, tempfile
    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(16).outer_wall().goal((8, 8)).build()
    >>> path = lt.save_field(os.path.join(tempfile.mkdtemp(), "f.npz"), scene, lt.solve(scene))
    >>> u, meta = lt.load_field(path, scene)
    >>> meta["representation"], meta["criterion"], u.shape
    ('log', 'exact', (16, 16))
    """
    meta = {k: getattr(result, k, None) for k in META_KEYS}
    meta["scene"] = scene.name
    meta["representation"] = getattr(result, "representation", "temperature")
    meta["code"] = code_digest()
    meta["map"] = map_record(scene)               # its file and metres, for 'lbbc view'
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, u=result.u, kind=scene.kind, values=scene.values,
                                history=result.history, meta=np.array(json_text(meta)))
    return path


def load_field(path, scene=None):
    """``(u, meta)`` from ``path``; with ``scene``, check that the field belongs to it.

    Every way a file can fail to be a saved field -- missing, empty, truncated, not an
    archive, an array missing or of the wrong shape or type, metadata that is not a solve's
    -- is one :class:`LbbcError` line naming the file and what was expected.
    """
    expected = "expected an .npz from 'lbbc solve --save'"
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("u", "kind", "values", "meta") if k not in z.files]
            if missing:
                raise LbbcError(f"{path}: not a saved field (no array {missing[0]!r}); {expected}")
            u, kind, values = z["u"], z["kind"], z["values"]
            meta = json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise LbbcError(f"{path}: no such file; expected a field saved by 'lbbc solve --save'") from None
    except LbbcError:
        raise
    except (OSError, ValueError, KeyError, EOFError, TypeError, zipfile.BadZipFile, zlib.error,
            json.JSONDecodeError) as e:
        text = str(e).splitlines()[0][:100] if str(e) else type(e).__name__
        if isinstance(e, EOFError) or "pickle" in text or isinstance(e, zipfile.BadZipFile):
            text = "empty" if os.path.exists(path) and os.path.getsize(path) == 0 else \
                "not an .npz archive, or a truncated one"
        raise LbbcError(f"{path}: not a saved field ({text}); {expected}") from None
    if not isinstance(meta, dict) or meta.get("representation", "temperature") not in REPRESENTATIONS:
        raise LbbcError(f"{path}: meta: expected a solve's metadata with a representation "
                        f"({', '.join(REPRESENTATIONS)}); {expected}")
    if kind.ndim != 2 or values.shape != kind.shape or kind.dtype != np.uint8:
        raise LbbcError(f"{path}: kind, values: expected a uint8 grid of cell kinds and float "
                        f"temperatures of one shape; {expected}")
    if u.shape != kind.shape or u.dtype != np.float64:
        raise LbbcError(f"{path}: u: expected a float64 array of the scene's shape {kind.shape}")
    if scene is not None:
        if kind.shape != scene.shape:
            raise LbbcError(f"{path}: the field is {kind.shape[0]}x{kind.shape[1]} but the scene "
                            f"{scene.name!r} is {scene.shape[0]}x{scene.shape[1]}; expected a field of this scene")
        if not (np.array_equal(kind, scene.kind) and np.array_equal(values, scene.values)):
            raise LbbcError(f"{path}: the field was solved for other walls or another goal than "
                            f"scene {scene.name!r}; expected a field of this scene")
    return u, meta

"""Saved fields: ``.npz`` with the field, the scene's arrays and the solve metadata.

Loading never unpickles (``allow_pickle=False``) and refuses a field whose scene
arrays differ from the scene it is meant for.
"""

import json

import numpy as np

from .errors import LbbcError
from .files import atomic_path

META_KEYS = ("iterations", "converged", "max_change", "omega", "method", "arch",
             "precision", "seconds", "compile_seconds", "tol")


def save_field(path, scene, result):
    """Write ``result.u`` with ``scene``'s kind/values and the solve metadata to ``path``."""
    meta = {k: getattr(result, k) for k in META_KEYS}
    meta["scene"] = scene.name
    meta["representation"] = getattr(result, "representation", "temperature")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, u=result.u, kind=scene.kind, values=scene.values,
                                history=result.history, meta=np.array(json.dumps(meta)))
    return path


def load_field(path, scene=None):
    """``(u, meta)`` from ``path``; with ``scene``, check that the field belongs to it."""
    try:
        with np.load(path, allow_pickle=False) as z:
            u, kind, values = z["u"], z["kind"], z["values"]
            meta = json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise LbbcError(f"{path}: no such file; expected a field saved by 'lbbc solve --save'") from None
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as e:
        text = str(e).splitlines()[0][:100] if str(e) else type(e).__name__
        why = "not an .npz archive" if "pickle" in text else text     # numpy's words for it
        raise LbbcError(f"{path}: not a saved field ({why}); "
                        "expected an .npz from 'lbbc solve --save'") from None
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

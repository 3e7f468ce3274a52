"""One explicit, idempotent ``ti.init`` and safe probing of Taichi backends.

Nothing here runs at import.  ``init`` starts Taichi once; calling it again with
the same arch and precision does nothing, with another it resets Taichi (every
Taichi field and ndarray made before becomes invalid, and frees nothing of the next
program when collected).  Probing an arch runs in a child process, since some backends
(OpenGL on a machine without a GPU) kill the process that tries them.
"""

import contextlib
import functools
import io
import json
import os
import subprocess
import sys

from .errors import LbbcError
from .validation import positive

ARCHS = ("cpu", "vulkan", "cuda", "metal", "opengl")
PRECISIONS = ("f64", "f32")
#: Taichi 1.7.4's CPU backend hands a parallel loop to threads in runs of 512 iterations:
#: a loop of ``THREAD_STRIDE n`` iterations whose first of every ``THREAD_STRIDE`` does
#: item ``q // THREAD_STRIDE`` puts each item (a robot's curve, a batch's field, a factor's
#: block) on a thread of its own.  The kernels that run one item a thread use it.
THREAD_STRIDE = 512

_state = {"arch": None, "precision": None, "threads": None, "generation": 0}


@functools.lru_cache(maxsize=None)
def probe(arch):
    """Whether ``arch`` works here, in a child process.

    Returns
    -------
    dict
        ``{"arch", "available", "f64", "reason"}``; ``reason`` says why an arch
        is unavailable (a crash, a fallback to another arch, an error).
    """
    if arch not in ARCHS:
        raise LbbcError(f"arch: unknown arch {arch!r}; expected one of {', '.join(ARCHS)}")
    cmd = [sys.executable, "-m", "lbbc_taichi._probe", arch]
    env = dict(os.environ, TI_LOG_LEVEL="error")
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    except subprocess.TimeoutExpired:
        return {"arch": arch, "available": False, "f64": False, "reason": "probe timed out"}
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode != 0 or not lines:
        why = f"probe process died (exit code {done.returncode})"
        return {"arch": arch, "available": False, "f64": False, "reason": why}
    return json.loads(lines[-1])


def available_archs():
    """The archs that work here (``cpu`` first)."""
    return [a for a in ARCHS if a == "cpu" or probe(a)["available"]]


def _ti_arch(arch):
    import taichi as ti

    return {"cpu": ti.cpu, "vulkan": ti.vulkan, "cuda": ti.cuda,
            "metal": ti.metal, "opengl": ti.opengl}[arch]


def init(arch="cpu", precision="f64", *, offline_cache=True, threads=None):
    """Start Taichi on ``arch`` with ``precision`` (``"f64"`` or ``"f32"``) and, on the CPU,
    at most ``threads`` threads (default: one per core).

    Idempotent: a second call with the same arguments does nothing.  Asking for
    an arch that is not available raises :class:`LbbcError` listing those that
    are; so does ``precision="f64"`` on an arch without float64.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> lt.init("cpu", "f64")
    >>> lt.init("tpu")
    Traceback (most recent call last):
    lbbc_taichi.errors.LbbcError: arch: unknown arch 'tpu'; expected one of cpu, vulkan, cuda, metal, opengl
    """
    if threads is not None:
        threads = positive(threads, "threads")
    if arch not in ARCHS:
        raise LbbcError(f"arch: unknown arch {arch!r}; expected one of {', '.join(ARCHS)}")
    if precision not in PRECISIONS:
        raise LbbcError(f"precision: unknown precision {precision!r}; expected f64 or f32")
    if _state["arch"] == arch and _state["precision"] == precision and threads in (None, _state["threads"]):
        return
    if arch != "cpu":
        found = probe(arch)
        if not found["available"]:
            raise LbbcError(f"arch: {arch} is not available here ({found['reason']}); "
                            f"available: {', '.join(available_archs())}")
        if precision == "f64" and not found["f64"]:
            raise LbbcError(f"precision: {arch} has no float64 here; use precision='f32'")
    import taichi as ti

    if _state["arch"] is not None:
        _disown_ndarrays()
        ti.reset()
    fp = ti.f64 if precision == "f64" else ti.f32
    extra = {"cpu_max_num_threads": threads} if threads else {}
    with contextlib.redirect_stdout(io.StringIO()):  # ti.init prints its arch on stdout
        ti.init(arch=_ti_arch(arch), default_fp=fp, default_ip=ti.i32,
                offline_cache=offline_cache, log_level=ti.WARN, **extra)
    _state.update(arch=arch, precision=precision, threads=threads,
                  generation=_state["generation"] + 1)


def _free_nothing(ndarray):
    """The ``__del__`` of an ndarray whose program :func:`init` reset (its memory went with
    that program)."""


@functools.lru_cache(maxsize=None)
def _disowned(cls):
    return type(f"Disowned{cls.__name__}", (cls,), {"__del__": _free_nothing})


def _disown_ndarrays():
    """Before ``ti.reset()``: free the ndarrays nothing holds (while their program lives),
    and disown those still held.  Taichi 1.7's ndarray frees itself, when collected, in the
    program running *then*: after a reset, that is the new program, and its pointer, now
    dangling, can be a live array's of the new program (seen: arrays made after an
    ``init`` read another array's numbers once an array made before it was collected)."""
    import gc

    from taichi.lang._ndarray import Ndarray

    gc.collect()
    for obj in gc.get_objects():
        if isinstance(obj, Ndarray) and type(obj).__del__ is not _free_nothing:
            obj.__class__ = _disowned(type(obj))


def generation():
    """How many times Taichi was started: device arrays of an earlier start are invalid."""
    return _state["generation"]


def threads():
    """The CPU thread limit given to :func:`init` (``None``: one per core)."""
    return _state["threads"]


def current():
    """``(arch, precision)`` of the running Taichi, or ``(None, None)``."""
    return _state["arch"], _state["precision"]


def require():
    """The running ``(arch, precision)``; starts the CPU in f64 when nothing runs yet."""
    if _state["arch"] is None:
        init()
    return current()


def float_types():
    """``(taichi, numpy)`` float types of the running precision (Taichi started if need be)."""
    import numpy as np
    import taichi as ti

    _, precision = require()
    return (ti.f64, np.float64) if precision == "f64" else (ti.f32, np.float32)


def kernel_array(array, dtype):
    """``array`` as a kernel's argument of numpy ``dtype``: on the CPU the numpy array itself
    (a kernel reads and writes it in place: no copy, no second allocation), elsewhere a
    copy on the device (:func:`to_device`)."""
    import numpy as np

    array = np.ascontiguousarray(array, dtype=dtype)
    if require()[0] == "cpu":
        return array
    return to_device(array, _taichi_type(dtype))


def empty(shape, dtype):
    """An uninitialised kernel argument of numpy ``dtype``: on the CPU a numpy array (not
    zeroed, as a Taichi ndarray is), elsewhere a Taichi ndarray on the device."""
    import numpy as np
    import taichi as ti

    if require()[0] == "cpu":
        return np.empty(shape, dtype=dtype)
    return ti.ndarray(_taichi_type(dtype), shape=shape)


def _taichi_type(dtype):
    """The Taichi type of a kernel argument of numpy ``dtype``."""
    import numpy as np
    import taichi as ti

    kinds = {np.dtype(np.int32): ti.i32, np.dtype(np.float64): ti.f64,
             np.dtype(np.float32): ti.f32, np.dtype(np.uint8): ti.u8}
    return kinds[np.dtype(dtype)]


def host(array):
    """A kernel argument (:func:`kernel_array`) or a Taichi ndarray as a numpy array."""
    import numpy as np

    return array if isinstance(array, np.ndarray) else array.to_numpy()


def to_device(array, dtype):
    """A Taichi ndarray of ``dtype`` holding a copy of ``array`` (for a vector ``dtype``,
    the last axis of ``array`` holds the vectors)."""
    import numpy as np
    import taichi as ti

    vector = isinstance(dtype, ti.lang.matrix.MatrixType)
    out = ti.ndarray(dtype, shape=array.shape[:-1] if vector else array.shape)
    out.from_numpy(np.ascontiguousarray(array))
    return out

"""A map's planner, set up once: its factorization, its goals' fields, its edits, on disk.

``Planner(scene)`` does what every goal on the map shares -- for the direct method the
sparse factorization of the map's 5-point matrix (:class:`.solvers.direct.Factor`) -- and
then answers goals from it, in the style of PyAMG's ``ml = solver(A); ml.solve(b)``:

    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(32).outer_wall().build()
    >>> planner = lt.Planner(scene)
    >>> field = planner.field((5, 5))                  # == lt.solve(scene.with_goal((5, 5)))
    >>> planner.plan([(20, 20)], (5, 5)).status
    ['reached']

Its factorization lives in the per-process cache of factorizations (keyed by the map's
content and bounded in bytes, ``lt.factor_cache``), which :func:`.solve`,
:func:`.solve_many`, the scenarios and the suite share, so that a planner, and every solve of
the same map, factor it once.  The planner holds its own reference: the cache may drop it,
the planner keeps it.  Fields it has made are kept too, newest first, up to
``FIELD_CACHE_BYTES``; :meth:`Planner.info` says what it holds, :meth:`Planner.clear` drops
the fields.

``save(path)`` writes one ``.npz`` (no pickle): the map's cells and content digest, the
package version and source digest, the solve options, the factor's arrays and a checksum of
each array; ``Planner.load(path, scene)`` checks the digest against ``scene``, the version
and source against this package's, every checksum, and the factor's structure and signs
(:func:`read`), and takes the factor back without factoring.  ``update(block=..., free=...)`` edits the map and sets it
up again: its fields are those of a cold set-up of the edited map, exactly.

Methods other than ``direct`` have no set-up to share; a planner of one of them solves each
goal when asked (and keeps the fields all the same).
"""

import collections
import hashlib
import json
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import LbbcError
from .provenance import code_digest
from .representation import DEFAULT
from .scene import WALL, Scene
from .scene.model import require_map, walls_digest
from .version import __version__

#: Bytes of fields a planner keeps (its most recent goals').
FIELD_CACHE_BYTES = 256 << 20
#: What a planner file says it is.
FORMAT = "lbbc-planner"


@dataclass
class ScriptedPlan:
    """Robots planned while the map changed (:meth:`Planner.plan_events`).

    Attributes
    ----------
    paths : list of (k, 2) int arrays
        Each robot's whole walk, across every re-plan, one cell per step (a robot that
        cannot go on waits in place until the next event).
    status : list of str
        ``reached``, ``stuck``, ``timeout``, ``unreachable`` (at the end) or ``blocked``
        (an event blocked the cell it stood on).
    events : list of dict
        Per event carried out: ``step``, ``action``, ``cells`` (how many), ``stopped`` (the
        robots it stopped).
    timeline : list of (step, Scene)
        The map from each step on (the first at 0).
    fields : list of SolveResult
        The goal's field on each of them.
    """

    paths: list
    status: list
    events: list
    timeline: list
    fields: list

    def rows(self):
        """One dict per robot: ``start``, ``status``, ``length`` (octile, of its moves),
        ``steps`` (waits included), ``turns``."""
        from .agents.metrics import octile_length, turns

        out = []
        for p, st in zip(self.paths, self.status):
            moves = p[np.concatenate([[True], np.any(np.diff(p, axis=0) != 0, axis=1)])]
            out.append({"start": [int(v) for v in p[0]], "status": st,
                        "length": octile_length(moves) if len(moves) > 1 else 0.0,
                        "steps": len(p) - 1, "turns": turns(moves)})
        return out


class Planner:
    """A map set up once for many goals.

    Parameters
    ----------
    scene : Scene
        The map (its goal, if any, is ignored: goals come with each call).
    method : str, optional
        As for :func:`.solve` (default: the representation's, ``direct`` for the log field).
    representation : str
        The fields' representation (default the planning default, ``log``).
    **options
        As for :func:`.solve_many` (``tol``, ``max_iter``, ``omega``, ``memory``).
    """

    def __init__(self, scene, method=None, representation=DEFAULT, _factor=None, **options):
        from . import backend
        from .solvers import _options

        if not isinstance(scene, Scene):
            raise LbbcError(f"Planner: expected a Scene, got {type(scene).__name__}")
        backend.require()
        self.scene = scene
        self.method = method
        self.representation = representation
        self.options = dict(options)
        probe = scene.with_goal(tuple(np.argwhere(scene.kind != WALL)[0])) \
            if (scene.kind != WALL).any() else None
        if probe is None:
            raise LbbcError(f"{scene.name or 'scene'}: the map has no open cell; expected one")
        opts = _options(probe, method, self.options.get("omega"), self.options.get("tol"),
                        self.options.get("max_iter"), None, None, representation,
                        self.options.get("memory"))
        self.resolved_method = opts.method.name
        self.note = opts.note                # why it is not the default's direct method
        self._fields = collections.OrderedDict()
        self._factor = None
        if self.resolved_method == "direct":
            from .solvers import direct

            base = scene.kind != WALL
            self._factor = (direct.FACTORS.factor(base) if _factor is None
                            else direct.FACTORS.keep(base, _factor))

    @property
    def factor(self):
        """The map's factorization (``None`` where the method needs none), set up again if
        :func:`.init` reset Taichi since it was made (its device arrays went with that
        program)."""
        from . import backend
        from .solvers import direct

        if self._factor is not None and self._factor.generation != backend.generation():
            self._factor = direct.FACTORS.factor(self.scene.kind != WALL)
        return self._factor

    def __repr__(self):
        h, w = self.scene.shape
        what = (f"factor of {self.factor.n:,} cells, {self.factor.nnz:,} entries"
                if self.factor is not None else "no set-up")
        return f"Planner({self.scene.name or 'scene'}, {h}x{w}, {self.resolved_method}: {what})"

    @property
    def nbytes(self):
        """Bytes the planner holds: its factorization and the fields it keeps."""
        return ((self.factor.nbytes if self.factor is not None else 0)
                + sum(r.u.nbytes for r in self._fields.values()))

    # -- fields -------------------------------------------------------------------------

    def fields(self, goals):
        """One :class:`.SolveResult` per goal (distinct free cells), each equal to
        ``solve(scene.with_goal(goal), method, ...)``; the new ones solved in one batch."""
        from .solvers import direct, solve_many

        goals = [self.scene._cell(g, f"goals[{k}]") for k, g in enumerate(goals)]
        todo = [g for g in dict.fromkeys(goals) if g not in self._fields]
        if todo:
            if self.factor is not None:
                direct.FACTORS.keep(self.scene.kind != WALL, self.factor)
            for g, r in zip(todo, solve_many(self.scene, todo, self.method,
                                             representation=self.representation,
                                             **self.options)):
                self._fields[g] = r
        for g in goals:
            self._fields.move_to_end(g)
        out = [self._fields[g] for g in goals]
        while len(self._fields) > 1 and sum(r.u.nbytes for r in self._fields.values()) \
                > FIELD_CACHE_BYTES:
            self._fields.popitem(last=False)
        return out

    def info(self):
        """What the planner holds: ``{"method", "factor": (cells, bytes) or None, "fields":
        the goals whose fields it keeps (newest last), "field_bytes", "field_limit"}``."""
        f = self._factor
        return {"method": self.resolved_method,
                "factor": (f.n, f.nbytes) if f is not None else None,
                "fields": list(self._fields), "field_limit": FIELD_CACHE_BYTES,
                "field_bytes": sum(r.u.nbytes for r in self._fields.values())}

    def clear(self):
        """Drop the fields the planner keeps (its factor stays: it is the planner's set-up)."""
        self._fields.clear()

    def field(self, goal):
        """The :class:`.SolveResult` of ``goal`` (a free cell)."""
        return self.fields([goal])[0]

    # -- robots -------------------------------------------------------------------------

    def plan(self, starts, goal, **options):
        """:func:`.plan` from ``starts`` to ``goal`` on the planner's field of it."""
        from .agents import plan

        return plan(self.scene.with_goal(goal), self.field(goal), starts=starts, **options)

    def team(self, starts, goals, **options):
        """:func:`.plan_together` of robots from ``starts`` to their ``goals``, each goal's
        field from the planner."""
        from .agents import plan_together

        goals = [tuple(int(v) for v in g) for g in goals]
        distinct = list(dict.fromkeys(goals))
        fields = dict(zip(distinct, self.fields(distinct)))
        return plan_together(self.scene, starts, goals, fields=[fields[g] for g in goals],
                             **options)

    def plan_events(self, starts, goal, events=None, *, max_steps=None, **options):
        """:func:`.plan` from ``starts`` to ``goal`` while the map changes: ``events`` (default
        the scene's ``meta["events"]``, from a scene file's ``[[events]]``) are dicts of
        ``step``, ``action`` (``"block"`` or ``"free"``) and ``cells``.  The robots move on
        the field of the map as it is; after an event's step the map is edited
        (:meth:`update`, on a copy of this planner) and every robot still on its way plans
        again from where it stands, on the new field, so that none walks into a cell that was
        just blocked.  A robot standing on a cell that an event blocks stops there
        (``blocked``).  Returns a :class:`ScriptedPlan`."""
        from .agents import plan
        from .validation import count

        events = list(self.scene.meta.get("events", ()) if events is None else events)
        events.sort(key=lambda e: int(e["step"]))
        h, w = self.scene.shape
        total = 8 * (h + w) if max_steps is None else count(max_steps, "max_steps", 1)
        run = Planner(self.scene, self.method, self.representation, _factor=self.factor,
                      **self.options)
        goal = run.scene._cell(goal, "goal")
        starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
        paths = [[tuple(int(v) for v in s)] for s in starts]
        status = ["moving"] * len(paths)
        timeline, fields, done_events, t = [(0, run.scene)], [], [], 0
        for k in range(len(events) + 1):
            end = min(int(events[k]["step"]), total) if k < len(events) else total
            active = [i for i, st in enumerate(status) if st not in ("reached", "blocked")]
            field = run.field(goal)
            fields.append(field)
            if active and end > t:
                r = plan(run.scene.with_goal(goal), field, starts=[paths[i][-1] for i in active],
                         max_steps=end - t, **options)
                for i, path, st in zip(active, r.paths, r.status):
                    paths[i] += [tuple(int(v) for v in c) for c in path[1:]]
                    status[i] = st
                    if st != "reached" and k < len(events):   # it waits for the map to
                        paths[i] += [paths[i][-1]] * (end + 1 - len(paths[i]))   # change
            t = end
            if k == len(events) or t >= total:
                break
            ev = events[k]
            cells = np.asarray(ev["cells"], dtype=np.int64).reshape(-1, 2)
            action = ev["action"]
            stopped = []
            if action == "block":
                on = {tuple(c) for c in cells.tolist()}
                stopped = [i for i, st in enumerate(status)
                           if st != "reached" and paths[i][-1] in on]
                for i in stopped:
                    status[i] = "blocked"
            run.update(**{action: [tuple(c) for c in cells.tolist()]})
            timeline.append((t, run.scene))
            done_events.append({"step": t, "action": action, "cells": len(cells),
                                "stopped": stopped})
        return ScriptedPlan(paths=[np.asarray(p, dtype=np.int64) for p in paths], status=status,
                            events=done_events, timeline=timeline, fields=fields)

    # -- edits --------------------------------------------------------------------------

    def update(self, block=(), free=()):
        """Make the cells ``block`` walls and the cells ``free`` free (:meth:`.Scene.with_edits`)
        and set the edited map up: the factorization re-factors only the rows the edit
        changes (:meth:`.direct.Factor.edited`) where every cell it opens had a row in it
        (a cell that was free when the map was first set up), and is made again otherwise.
        Every field after it is that of a cold set-up of the edited map.  Returns the
        planner."""
        edited = self.scene.with_edits(block=block, free=free)
        factor = None
        if self.factor is not None:
            factor = self.factor.edited(edited.kind != WALL)
        fresh = Planner(edited, self.method, self.representation, _factor=factor,
                        **self.options)
        self.__dict__.update(fresh.__dict__)
        return self

    def require_map(self, scene, what="planner"):
        """A one-line error unless ``scene`` has this planner's walls (a goal may differ)."""
        radius = self.scene.meta.get("radius")
        other = (f"{self.scene.name or 'a map'!r}, {'x'.join(map(str, self.scene.shape))}"
                 + (f", for a body of radius {radius:g} cells" if radius else ""))
        require_map(scene, map_key(self.scene), what, other)

    # -- files --------------------------------------------------------------------------

    def save(self, path):
        """Write the planner to ``path`` (``.npz``, written whole or not at all), each array
        with its checksum in the header."""
        from .files import atomic_path

        arrays = {"walls": self.scene.kind == WALL}
        if self.factor is not None:
            arrays |= {f"factor_{k}": v for k, v in self.factor.export().items()}
        header = {"format": FORMAT, "version": __version__, "code": code_digest(),
                  "digest": map_key(self.scene), "name": self.scene.name,
                  "radius": float(self.scene.meta.get("radius", 0.0)),
                  "method": self.method, "resolved_method": self.resolved_method,
                  "representation": self.representation, "options": self.options,
                  "checksums": {k: checksum(v) for k, v in arrays.items()}}
        arrays["header"] = np.array(json.dumps(header))
        path = Path(path)
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        return path

    @classmethod
    def load(cls, path, scene):
        """The planner saved at ``path`` for ``scene``'s map: refused in one line when the
        file is not a planner, is of another package version, or of another map."""
        from .solvers import direct

        header, saved = read(path, scene)
        factor = None
        if saved is not None:
            try:
                factor = direct.Factor(scene.kind != WALL, saved=saved)
            except (KeyError, ValueError) as e:
                raise LbbcError(f"{path}: the factor does not fit the map ({e}); expected "
                                "the file lbbc prepare wrote") from None
        return cls(scene, header["method"], header["representation"], _factor=factor,
                   **header["options"])


def map_key(scene):
    """The digest a planner is known by: of the map's walls (a goal is no part of it)."""
    return walls_digest(scene)


def checksum(array):
    """A hex digest of an array's type, shape and bytes."""
    a = np.ascontiguousarray(array)
    h = hashlib.sha256(f"{a.dtype.str} {a.shape}".encode())
    h.update(memoryview(a.reshape(-1).view(np.uint8)))
    return h.hexdigest()[:32]


#: The header's keys a planner needs, and their JSON types.
HEADER_TYPES = {"method": (str, type(None)), "representation": str, "options": dict,
                "checksums": dict, "radius": (int, float)}


def read(path, scene):
    """``(header, factor arrays or None)`` of the planner file ``path``, checked: a planner,
    of this package version and source (:func:`.provenance.code_digest`), of ``scene``'s
    map; every array as the checksum the header holds for it says, and the factor's a
    factor of that map (:func:`.solvers.direct.check_saved`); else a one-line error."""
    from .solvers.direct import check_saved

    path = Path(path)
    again = "expected the file lbbc prepare wrote (prepare it again)"
    try:
        data = _mapped(path)
        header = json.loads(str(data["header"]))
    except FileNotFoundError:
        raise LbbcError(f"{path}: no such file; expected a planner (lbbc prepare)") from None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise LbbcError(f"{path}: not a planner file ({str(e)[:80]}); expected one that lbbc "
                        "prepare wrote") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise LbbcError(f"{path}: not a planner file; expected one that lbbc prepare wrote")
    if header.get("version") != __version__ or header.get("code") != code_digest():
        raise LbbcError(f"{path}: a planner of lbbc-taichi {header.get('version')} (code "
                        f"{header.get('code')}); expected {__version__} (code {code_digest()}): "
                        "prepare it again")
    for key, types in HEADER_TYPES.items():
        if not isinstance(header.get(key), types):
            raise LbbcError(f"{path}: header key {key!r} is {header.get(key)!r}; {again}")
    if header.get("digest") != map_key(scene):
        shape = "x".join(map(str, data["walls"].shape)) if "walls" in data else "?"
        radius, want = header.get("radius", 0.0), float(scene.meta.get("radius", 0.0))
        body = (lambda r: f", for a body of radius {r:g} cells" if r else ", for a point robot")
        bodies = (body(radius), body(want)) if radius != want else ("", "")
        raise LbbcError(f"{path}: a planner of another map ({header.get('name')!r}, {shape}"
                        f"{bodies[0]}); expected one of {scene.name or 'this map'} "
                        f"({'x'.join(map(str, scene.shape))}{bodies[1]}): prepare it again")
    sums = header["checksums"]
    arrays = sorted(set(data) - {"header"})
    if sorted(sums) != arrays:
        odd = sorted(set(sums) ^ set(arrays))[0]
        raise LbbcError(f"{path}: array {odd!r} is {'missing' if odd in sums else 'extra'} "
                        f"against the header's checksums; {again}")
    saved = {k[len("factor_"):]: v for k, v in data.items() if k.startswith("factor_")}
    wrong = None
    with ThreadPoolExecutor(2) as pool:           # hashlib lets go of the GIL: both cores
        sums_now = {name: pool.submit(checksum, data[name]) for name in arrays}
        try:
            if saved:
                check_saved(saved, scene.kind != WALL)
        except ValueError as e:
            wrong = str(e)
        for name in arrays:
            if sums_now[name].result() != sums[name]:
                raise LbbcError(f"{path}: array {name!r} fails its checksum (the file changed "
                                f"after it was written); {again}")
    if data["walls"].shape != scene.shape or not np.array_equal(data["walls"],
                                                                scene.kind == WALL):
        raise LbbcError(f"{path}: its walls are not the map's its header names; {again}")
    if wrong is not None:
        raise LbbcError(f"{path}: not a factor of this map (factor_{wrong}); {again}")
    return header, (saved or None)


def _mapped(path):
    """The arrays of the ``.npz`` at ``path``, each mapped from the file where it is stored
    whole (``np.savez``'s way: no compression), so that loading copies nothing: each page is
    read in place, once for its checksum, and again when a solve touches it; read as usual
    otherwise.  The zip's checksums are not read: the header holds each array's own
    (:func:`read` checks them)."""
    out = {}
    with zipfile.ZipFile(path) as z, open(path, "rb") as fh:
        for info in z.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if info.compress_type != zipfile.ZIP_STORED:
                with z.open(info) as member:
                    out[name] = np.lib.format.read_array(member, allow_pickle=False)
                continue
            fh.seek(info.header_offset)
            local = fh.read(30)
            if local[:4] != b"PK\x03\x04":
                raise ValueError(f"member {info.filename}: no local header")
            start = info.header_offset + 30 + int.from_bytes(local[26:28], "little") \
                + int.from_bytes(local[28:30], "little")
            fh.seek(start)
            version = np.lib.format.read_magic(fh)
            read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                           else np.lib.format.read_array_header_2_0)
            shape, fortran, dtype = read_header(fh)
            if dtype.hasobject:
                raise ValueError(f"member {info.filename}: objects; expected numbers")
            if int(np.prod(shape)) == 0 or dtype.kind in "US":
                fh.seek(start)
                out[name] = np.lib.format.read_array(fh, allow_pickle=False)
                continue
            out[name] = np.memmap(path, dtype=dtype, mode="c", offset=fh.tell(), shape=shape,
                                  order="F" if fortran else "C")
    return out


def preload(path, scene):
    """Check the planner file ``path`` against ``scene`` and let the first solve of its map
    in this process take its factor instead of factoring (``--planner``); returns the
    file's header."""
    from .solvers import direct

    header, saved = read(path, scene)
    if saved is not None:
        direct.FACTORS.offer(scene.kind != WALL, saved)
    return header

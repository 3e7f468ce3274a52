"""Team plans in the MAPF field's result format, LaCAM's, which its visualizers read.

A result file holds ``key=value`` lines -- ``agents``, ``map_file``, ``solver``, ``solved``,
``soc``, ``soc_lb``, ``makespan``, ``comp_time`` (ms), ``starts``, ``goals`` -- then
``solution=`` and one line per step, ``t:(x,y),(x,y),...`` with ``x`` the column and ``y``
the row.  Other keys are kept and not read; this package adds ``moves=`` (4 or 8) to the
files it writes, and a file without it is on the field's model, 4.

:func:`read_plan` reads one, ours or a peer's; :func:`check_plan` checks every rule of its
model on a map (the robots' count on every line, starts and goals, cells in the grid and
free, legal moves, vertex, swap and crossing conflicts, every robot on its goal when
``solved=1``) and recomputes its figures, to compare with what the file says.  The first
violation is one :class:`LbbcError` line naming the file and the line.
"""

import re
from pathlib import Path

import numpy as np

from ..errors import LbbcError
from ..files import write_text
from .conflicts import KINDS, check_moves, illegal_moves, shortest_costs, team_conflicts

_CELL = re.compile(r"\((-?\d+),(-?\d+)\)")
#: Keys whose numbers a check compares with its own.
FIGURES = ("soc", "soc_lb", "makespan")


def _xy(cell):
    """A ``(row, col)`` cell as the file writes it, ``(x,y)``."""
    return f"({int(cell[1])},{int(cell[0])})"


def _cells(text):
    """``[(row, col), ...]`` of ``(x,y),(x,y),...``."""
    return [(int(y), int(x)) for x, y in _CELL.findall(text)]


def plan_text(result, map_file, comp_time_ms=None, solver="lbbc-taichi"):
    """A :class:`.TeamResult`'s plan as a result file's text."""
    paths = np.asarray(result.paths)
    if not len(paths):
        raise LbbcError("--out: the plan's paths were not recorded; expected record_paths=True")
    if result.success:                              # no steps after the last arrival
        paths = paths[:result.makespan + 1]

    def cells(rows):
        return "".join(f"({int(c)},{int(r)})," for r, c in rows)

    head = {"agents": len(result.status), "map_file": Path(map_file).name, "solver": solver,
            "solved": int(result.success), "soc": _number(result.sum_of_costs),
            "soc_lb": _number(result.lower_bound), "makespan": result.makespan,
            "comp_time": _number(1000.0 * (result.seconds + result.setup_seconds)
                                 if comp_time_ms is None else comp_time_ms),
            "moves": result.moves}
    lines = [f"{k}={v}" for k, v in head.items()]
    lines += [f"starts={cells(result.starts)}", f"goals={cells(result.goals)}", "solution="]
    lines += [f"{t}:{cells(step)}" for t, step in enumerate(paths)]
    return "\n".join(lines) + "\n"


def _number(v):
    v = float(v)
    return int(v) if v.is_integer() else round(v, 6)


def write_plan(path, result, map_file, comp_time_ms=None):
    """Write :func:`plan_text` to ``path``, whole or not at all."""
    return write_text(path, plan_text(result, map_file, comp_time_ms))


def _lines(path):
    try:
        return Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise LbbcError(f"{path}: cannot read it ({getattr(e, 'strerror', None) or e}); "
                        "expected a MAPF result file (lbbc team --out)") from None


def _header(lines):
    """The ``key=value`` lines before ``solution=``, as strings, and how many lines up to
    and with ``solution=`` (None: there is none)."""
    header = {}
    for k, line in enumerate(lines, 1):
        if line.strip() == "solution=":
            return header, k
        if "=" in line:
            key, value = line.split("=", 1)
            header[key.strip()] = value.strip()
    return header, None


def read_header(path):
    """The ``key=value`` lines of the result file ``path`` before ``solution=``, as strings
    (a file that solved nothing has no step after it)."""
    return _header(_lines(path))[0]


def read_plan(path):
    """``(header, starts, goals, paths, line)`` of the result file ``path``: its
    ``key=value`` lines as strings, the starts and goals ``(n, 2)`` and the steps
    ``(T+1, n, 2)`` as ``(row, col)``, and the line number of step 0; a one-line error for a
    file that is not one."""
    lines = _lines(path)
    header, k = _header(lines)
    steps = []
    if k is None:
        raise LbbcError(f"{path}: no 'solution=' line; expected a MAPF result file")
    try:
        n = int(header["agents"])
    except (KeyError, ValueError):
        raise LbbcError(f"{path}: agents: expected the robots' count, got "
                        f"{header.get('agents')!r}") from None
    for key in ("starts", "goals"):
        if key in header and len(_cells(header[key])) != n:
            raise LbbcError(f"{path}: {key}: {len(_cells(header[key]))} cells; expected {n}, "
                            "one per robot")
    for j, line in enumerate(lines[k:], k + 1):
        if not line.strip():
            continue
        t, sep, rest = line.partition(":")
        if not sep or not t.strip().isdigit() or int(t) != len(steps):
            raise LbbcError(f"{path}: line {j}: expected step {len(steps)} as "
                            f"'{len(steps)}:(x,y),...', got {line[:60]!r}")
        cells = _cells(rest)
        if len(cells) != n:
            raise LbbcError(f"{path}: line {j}: {len(cells)} robots at step {t}; expected {n}")
        steps.append(cells)
    if not steps:
        raise LbbcError(f"{path}: the solution has no step; expected one line per step")
    paths = np.asarray(steps, dtype=np.int64).reshape(len(steps), n, 2)
    starts = np.asarray(_cells(header["starts"]) if "starts" in header else paths[0])
    goals = np.asarray(_cells(header["goals"]) if "goals" in header else paths[-1])
    return header, starts.reshape(n, 2), goals.reshape(n, 2), paths, k + 1


def arrivals(paths, goals):
    """``(home, arrival)`` of a plan's ``(T+1, n, 2)`` steps: whether each robot ends on its
    goal, and the step from which it stays there (``T + 1`` where it does not)."""
    on = (paths == goals[None]).all(axis=2)                      # (T+1, n)
    stays = on[::-1].cumprod(axis=0)[::-1].astype(bool)          # on the goal from t on
    return stays[-1], len(paths) - stays.sum(axis=0)


def check_plan(scene, path, moves=None, map_file=None, plan=None):
    """Check the result file ``path`` on ``scene`` (its model ``moves``: the file's
    ``moves=``, else 4) and return its figures recomputed: ``{"agents", "solved", "soc",
    "soc_lb", "makespan", "moves", "conflicts"}``; a one-line :class:`LbbcError` at the
    first violation, and where a figure the file states is not the plan's.  ``plan``: the
    file as :func:`read_plan` read it, where the caller has."""
    header, starts, goals, paths, first = read_plan(path) if plan is None else plan
    if moves is None:
        said = header.get("moves", "4")
        moves = int(said) if said.isdigit() else said
    moves = check_moves(moves)
    if map_file is not None and "map_file" in header \
            and Path(header["map_file"]).name != Path(map_file).name:
        raise LbbcError(f"{path}: map_file: a plan of {header['map_file']!r}; expected one of "
                        f"{Path(map_file).name!r}")

    def fail(t, why):
        raise LbbcError(f"{path}: line {first + t}: step {t}: {why}")

    if not np.array_equal(paths[0], starts):
        i = int(np.flatnonzero((paths[0] != starts).any(axis=1))[0])
        fail(0, f"robot {i} at {_xy(paths[0, i])}, not its start {_xy(starts[i])}")
    placed = ("on a wall", "outside the grid")
    bad = illegal_moves(scene, paths, moves)      # a cell at step t, or a move from t to t + 1
    if bad:                                       # the first line it shows on, a cell first
        t, i, why = min(bad, key=lambda b: (b[0] + (b[2] not in placed), b[2] not in placed))
        if why in placed:
            fail(t, f"robot {i}: {why}")
        raise LbbcError(f"{path}: line {first + 1 + t}: steps {t} to {t + 1}: robot {i}: {why}")
    found = team_conflicts(paths)
    for kind in KINDS:
        if found[kind] and (kind != "cross" or moves == 8):
            t, i, j = found[kind][0]
            fail(t, f"robots {i} and {j}: a {kind} conflict")
    home, arrival = arrivals(paths, goals)
    solved = bool(home.all())
    if header.get("solved") == "1" and not solved:
        i = int(np.flatnonzero(~home)[0])
        fail(len(paths) - 1, f"robot {i} is not on its goal, and the file says solved=1")
    arrival = np.where(home, arrival, len(paths) - 1)
    step = np.abs(np.diff(paths, axis=0)).sum(axis=2)           # 0 wait, 1, 2 diagonal
    cost = np.where(step == 2, np.sqrt(2.0), 1.0)
    soc = float(sum(cost[:arrival[i], i].sum() for i in range(len(arrival))))
    figures = {"agents": len(starts), "solved": solved, "soc": _number(soc),
               "soc_lb": _number(shortest_costs(scene, starts, goals, moves).sum()),
               "makespan": int(arrival.max(initial=0)) if solved else len(paths) - 1,
               "moves": moves, "conflicts": 0}
    for key in FIGURES:
        if key in header and (solved or key == "soc_lb"):
            try:
                said = float(header[key])
            except ValueError:
                raise LbbcError(f"{path}: {key}: expected a number, got {header[key]!r}") from None
            if abs(said - figures[key]) > 1e-6 * max(1.0, abs(said)):
                raise LbbcError(f"{path}: {key}={header[key]}, but the plan's is "
                                f"{figures[key]}; expected the file's figures to be its plan's")
    return figures

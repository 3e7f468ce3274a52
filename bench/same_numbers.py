"""The same numbers before and after a change: fields, walks, curves, teams, lifelong plans and
suite rows of two checkouts, compared digest by digest.

    python bench/same_numbers.py BEFORE [AFTER] [--out bench/results]   # commits (AFTER: this tree)
    python bench/same_numbers.py --emit [--checkout DIR]                  # one checkout's digests

Each checkout runs in its own process (``--emit``), from a git worktree of the commit, on the
cpu backend with one thread, through the public API only, so that a redesign of the modules
behind it leaves the script unchanged.  Each digest is the sha1 of the arrays an answer is
made of, bit for bit: a field's values and its iteration count; a walk's paths and statuses;
the curves (smooth, shortened, with a body of radius 0.5); a team's and a lifelong plan's
paths; the rows of a suite's tasks, their timings left out.  The report, same-numbers.md,
lists every digest and says which differ; the exit status is 1 if any does.
"""

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAPS = ("random-32-32-20", "warehouse-10-20-10-2-1", "maze-128-128-10", "rmtst01",
        "random512-20-0", "maze512-1-1")


def sha1(*parts):
    """The digest of arrays and plain values, each with its dtype and shape."""
    import numpy as np

    h = hashlib.sha1()
    for p in parts:
        if isinstance(p, (list, tuple)) and p and isinstance(p[0], np.ndarray):
            h.update(str(len(p)).encode())
            for a in p:
                h.update(f"{a.dtype}{a.shape}".encode())
                h.update(np.ascontiguousarray(a).tobytes())
        elif isinstance(p, np.ndarray):
            h.update(f"{p.dtype}{p.shape}".encode())
            h.update(np.ascontiguousarray(p).tobytes())
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
    return h.hexdigest()


def emit(root):
    """Every digest of the checkout at ``root``, as a dict ``{section: {case: sha1}}``."""
    sys.path.insert(0, str(root))
    import numpy as np

    import lbbc_taichi as lt
    from lbbc_taichi.suite import read_suite, run_task, tasks_of

    lt.init("cpu", threads=1)
    data = root / "tests" / "data" / "movingai"
    out = {"fields": {}, "walks": {}, "curves": {}, "teams": {}, "lifelong": {}, "suite": {}}
    scenes = {}
    for name in MAPS:
        base = lt.load_scene(data / f"{name}.map")
        scen = data / (f"{name}.map.scen" if (data / f"{name}.map.scen").exists()
                       else next(p.name for p in data.glob(f"{name}*.scen")))
        goal = tuple(lt.load_scenarios(scen)[0].goal)
        scenes[name] = base, base.with_goal(goal)

    for name, (_, scene) in scenes.items():
        methods = lt.available_methods() if scene.kind.size <= 128 * 128 else ["direct", "mgcg"]
        for method in methods:
            for rep in lt.REPRESENTATIONS:
                try:
                    r = lt.solve(scene, method, representation=rep)
                except lt.LbbcError as e:      # a method that does not solve this field
                    out["fields"][f"{name} {method} {rep}"] = sha1(f"refused: {e}")
                    continue
                out["fields"][f"{name} {method} {rep}"] = sha1(r.u, r.iterations, r.converged)

    for name, (_, scene) in scenes.items():
        field = lt.solve(scene)
        starts = lt.random_free_cells(scene, 200, seed=1)
        for controller in lt.CONTROLLERS:
            for moves in (8, 4):
                w = lt.plan(scene, field, starts=starts, controller=controller, seed=3,
                            moves=moves)
                out["walks"][f"{name} {controller} m{moves}"] = sha1(w.paths, w.status)
        few = starts[:50]
        for shorten in (False, True):
            c = lt.plan(scene, field, starts=few, smooth=True, shorten=shorten)
            out["curves"][f"{name} {'taut' if shorten else 'smooth'}"] = sha1(c.curves,
                                                                              c.curve_status)
        if scene.kind.size <= 128 * 128:
            body = scene.with_radius(0.5)
            bstarts = lt.random_free_cells(body, 30, seed=2)
            c = lt.plan(body, lt.solve(body), starts=bstarts, smooth=True, shorten=True)
            out["curves"][f"{name} taut r0.5"] = sha1(c.curves, c.curve_status)

    for name in ("warehouse-10-20-10-2-1", "maze-128-128-10", "random512-20-0"):
        base = scenes[name][0]
        rng = np.random.default_rng(5)
        free = lt.random_free_cells(base, 120, seed=4)
        order = rng.permutation(len(free))
        starts, goals = free[order[:60]], free[order[60:]]
        for controller in ("descent", "lbbc"):
            for moves in (8, 4):
                t = lt.plan_together(base, starts, goals, controller=controller, moves=moves,
                                     seed=7, time_limit=60.0)
                out["teams"][f"{name} {controller} m{moves}"] = sha1(t.paths, t.status,
                                                                     int(t.steps))
        tasks = lt.random_free_cells(base, 200, seed=6)
        for moves in (8, 4):
            life = lt.plan_lifelong(base, starts[:20], tasks, steps=150, window=10, seed=8,
                                    moves=moves)
            out["lifelong"][f"{name} m{moves}"] = sha1(life.paths, life.tasks_done,
                                                       life.finished)

    with tempfile.TemporaryDirectory() as tmp:
        suite = Path(tmp) / "suite.toml"
        lines = ["batch = 16"]
        for name in MAPS[:4]:
            scen = next(p for p in data.glob(f"{name}*.scen"))
            lines += ["", "[[maps]]", f'map = "{data / (name + ".map")}"', f'scen = "{scen}"',
                      "limit = 40"]
        lines += ["", "[cases]", 'controllers = ["lbbc", "descent"]', 'paths = ["grid", "taut"]']
        suite.write_text("\n".join(lines) + "\n")
        maps, cases, batch, seed = read_suite(suite)
        kinds = {n: s.kind for n, s, _ in maps}
        for task in tasks_of(maps, cases, batch, seed):
            rows = run_task(kinds[task.map_name], task.map_name, task, seed, threads=1)
            rows = [{k: v for k, v in row.items() if not k.endswith("seconds")} for row in rows]
            out["suite"][task.key] = sha1(rows)
    return out


def git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def digests_of(tree):
    run = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--emit", "--checkout",
                          str(tree)], capture_output=True, text=True)
    if run.returncode:
        sys.exit(f"same_numbers: {tree}: {run.stderr.strip().splitlines()[-1]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def report(labels, runs):
    """The markdown report and the number of cases that differ."""
    before, after = runs
    lines = [f"# The same numbers: {labels[0]} against {labels[1]}", "",
             "    python bench/same_numbers.py " + " ".join(labels), ""]
    differ = 0
    for section in before:
        keys = sorted(set(before[section]) | set(after.get(section, {})))
        same = [k for k in keys if before[section].get(k) == after.get(section, {}).get(k)]
        differ += len(keys) - len(same)
        lines += [f"## {section}: {len(same)} of {len(keys)} the same", "",
                  "| case | before | after | |", "|---|---|---|---|"]
        for k in keys:
            b, a = before[section].get(k, "-"), after.get(section, {}).get(k, "-")
            lines.append(f"| {k} | `{b[:12]}` | `{a[:12]}` | {'same' if a == b else '**differs**'} |")
        lines.append("")
    lines.insert(4, f"**{differ} case(s) differ.**\n")
    return "\n".join(lines), differ


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("commits", nargs="*", help="BEFORE [AFTER]; AFTER defaults to this tree")
    ap.add_argument("--emit", action="store_true", help="print one checkout's digests")
    ap.add_argument("--checkout", default=str(ROOT))
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    if a.emit:
        print(json.dumps(emit(Path(a.checkout).resolve())))
        return 0
    if not 1 <= len(a.commits) <= 2:
        ap.error("expected BEFORE [AFTER]")
    labels = [a.commits[0], a.commits[1] if len(a.commits) == 2 else "this tree"]
    with tempfile.TemporaryDirectory() as tmp:
        trees = []
        for c in a.commits:
            trees.append(Path(tmp) / c)
            git("worktree", "add", "--detach", str(trees[-1]), c)
        try:
            runs = [digests_of(t) for t in trees] + ([] if len(trees) == 2 else [digests_of(ROOT)])
        finally:
            for t in trees:
                git("worktree", "remove", "--force", str(t))
    text, differ = report(labels, runs)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "same-numbers.md").write_text(text + "\n")
    (out / "same-numbers.json").write_text(json.dumps(dict(zip(labels, runs)), indent=1) + "\n")
    print(text.splitlines()[4])
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

"""The memory floor under a team step's ranking: each robot only reads the 9 keys around it
in its goal's field (and, for the second figure, the one key under it), in parallel, with
nothing else; a step's ranking cannot be faster than this on the machine.

    python bench/rank_floor.py [--robots 100000] [--size 1024] [--goals 64] [--launches 30]

Robots stand on random inner cells of a ``size``^2 grid, robot ``i`` heading for goal
``i % goals`` (as the big teams of ``bench/team.py``); the fields are random float64.
Prints the median and least milliseconds a launch.
"""

import argparse
import time

import numpy as np
import taichi as ti

nd1 = ti.types.ndarray(ndim=1)
nd3 = ti.types.ndarray(ndim=3)


@ti.kernel
def keys_around(cost: nd3, goal: nd1, pos: nd1, out: nd1):
    w = cost.shape[2]
    for i in range(goal.shape[0]):
        r, c = pos[i] // w, pos[i] % w
        s = 0.0
        for dr in ti.static(range(-1, 2)):
            for dc in ti.static(range(-1, 2)):
                s += cost[goal[i], r + dr, c + dc]
        out[i] = s


@ti.kernel
def key_under(cost: nd3, goal: nd1, pos: nd1, out: nd1):
    w = cost.shape[2]
    for i in range(goal.shape[0]):
        out[i] = cost[goal[i], pos[i] // w, pos[i] % w]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=100_000)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--goals", type=int, default=64)
    ap.add_argument("--launches", type=int, default=30)
    a = ap.parse_args(argv)
    ti.init(arch=ti.cpu, default_fp=ti.f64, log_level=ti.WARN)
    rng = np.random.default_rng(0)
    cost = rng.random((a.goals, a.size, a.size))
    inner = rng.integers(1, a.size - 1, size=(a.robots, 2))
    pos = (inner[:, 0] * a.size + inner[:, 1]).astype(np.int32)
    goal = (np.arange(a.robots) % a.goals).astype(np.int32)
    out = np.empty(a.robots)
    for kernel, what in ((keys_around, "the 9 keys around a robot"), (key_under, "its own key")):
        kernel(cost, goal, pos, out)
        times = []
        for _ in range(a.launches):
            t = time.perf_counter()
            kernel(cost, goal, pos, out)
            times.append(time.perf_counter() - t)
        print(f"{a.robots:,} robots, {a.goals} fields of {a.size}^2, {what}: median "
              f"{1e3 * np.median(times):.2f} ms, least {1e3 * min(times):.2f} ms a launch")


if __name__ == "__main__":
    main()

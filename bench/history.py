"""Before/after figures of a series of commits, measured side by side on this machine.

    python bench/history.py COMMIT [COMMIT ...] [--rounds 3] [--repeats 5] [--out bench/results]

Checks each commit out into a temporary git worktree and runs ``bench/speed.py`` of *this*
checkout on it (so every commit is measured by the same script), round-robin for
``--rounds`` rounds so that a slow spell of a noisy machine falls on every commit alike.
Reports per commit the median over rounds of each figure.  Writes changes.md and
changes.json.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from lbbc_taichi.files import write_text

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = (("solve_s", "4EGSOR 512^2 solve s", "{:.3f}"),
           ("omega_s", "of which auto omega s", "{:.3f}"),
           ("ms_per_iteration", "ms / iteration", "{:.3f}"),
           ("mcell_updates_per_s", "Mcell-updates/s", "{:.0f}"),
           ("cpu_per_wall", "cpu/wall", "{:.2f}"),
           ("compile_s_first", "compile s (first solve)", "{:.2f}"),
           ("agent_steps_per_s", "agent-steps/s (1e5 LBBC)", "{:.2e}"))


def git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("commits", nargs="+")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    runs = {c: [] for c in a.commits}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {}
        for c in a.commits:
            trees[c] = Path(tmp) / c
            git("worktree", "add", "--detach", str(trees[c]), c)
        try:
            for r in range(a.rounds):
                for c in a.commits:
                    out = subprocess.run([sys.executable, str(ROOT / "bench" / "speed.py"),
                                          "--repeats", str(a.repeats), "--checkout", str(trees[c])],
                                         capture_output=True, text=True, check=True)
                    runs[c].append(json.loads(out.stdout.strip().splitlines()[-1]))
                    print(f"round {r + 1} {c}: {runs[c][-1]['solve_s']:.3f} s", file=sys.stderr)
        finally:
            for c in a.commits:
                git("worktree", "remove", "--force", str(trees[c]))
    lines = ["# Before and after: the performance changes, commit by commit (cpu, float64)", "",
             f"Command: `python bench/history.py {' '.join(a.commits)} --rounds {a.rounds} "
             f"--repeats {a.repeats}`. Each figure is `bench/speed.py` on that commit: the median "
             f"over {a.rounds} round-robin rounds of medians of {a.repeats} runs. Solve: 4EGSOR, "
             "auto omega, `scenes/peers.toml` at 512x512, max change < 1e-10; agents: 100,000 "
             "LBBC agents on fig3b at 256x256.", "",
             "| commit | change | " + " | ".join(h for _, h, _ in COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    summary = {}
    for c in a.commits:
        med = {k: statistics.median(x[k] for x in runs[c]) for k, _, _ in COLUMNS}
        summary[c] = {"subject": git("log", "-1", "--format=%s", c), "median": med, "runs": runs[c]}
        subject = summary[c]["subject"].replace("|", "/")
        subject = subject if len(subject) <= 100 else subject[:99] + "…"
        start = "(the starting point) " if c == a.commits[0] else ""
        lines.append(f"| {git('rev-parse', '--short', c)} | {start}{subject} | "
                     + " | ".join(f.format(med[k]) for k, _, f in COLUMNS) + " |")
    out = Path(a.out)
    write_text(out / "changes.json", json.dumps(summary, indent=1))
    write_text(out / "changes.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

"""Env steps per second of one learner from two source trees, side by side: a change's cost.

Each measurement is a fresh process with ``PYTHONPATH`` set to one tree (a clone at the commit
before a change, and this one after it), running the measurement of
``benchmarks/offpolicy_throughput.py`` (replay learners) or ``benchmarks/onpolicy_throughput.py``
(the PPO family) from *this* tree on Hopper-v5; rounds alternate the order, and the ratio
after / before of the medians is printed (and written with ``--json``). ``--clock cpu`` times
each measurement by the process's CPU time instead of the wall clock (steps per CPU second),
which other jobs sharing the cores disturb far less.

    git clone -q . /tmp/before && git -C /tmp/before checkout -q HEAD~1
    python benchmarks/before_after.py --before /tmp/before --algos hdpg hdppo --rounds 3
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from rounds import run_rounds

HERE = Path(__file__).resolve().parent
ON_POLICY = ("ppo", "mhppo", "hdppo")
#: The off-policy benchmark's settings family of each replay learner.
FAMILY = {
    **dict.fromkeys(("ddpg", "mhddpg", "hdpg"), "ddpg"),
    **dict.fromkeys(("td3", "mhtd3", "hdtd3"), "td3"),
    **dict.fromkeys(("sac", "mhsac", "hdsac"), "sac"),
}


def measure(tree: Path, algo: str, steps: int, threads: int, seed: int, clock: str) -> float:
    """Steps per second of ``algo`` (per wall or CPU second, ``clock``) in a fresh process
    importing rewdecomp from ``tree``."""
    if algo in ON_POLICY:
        call = f"onpolicy_throughput.ours({algo!r}, {steps}, {seed})"
        module = "onpolicy_throughput"
    else:
        call = f"offpolicy_throughput.ours({algo!r}, {FAMILY[algo]!r}, 1000, {steps}, {seed})"
        module = "offpolicy_throughput"
    timer = "import time; time.perf_counter = time.process_time; " if clock == "cpu" else ""
    code = (
        f"import sys; sys.path.insert(0, {str(HERE)!r}); {timer}import torch; "
        f"torch.set_num_threads({threads}); import {module}; print({call})"
    )
    env = {**os.environ, "PYTHONPATH": str(tree), "REWDECOMP_QUIET": "1"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=tree, capture_output=True, text=True
    )
    if out.returncode != 0:
        raise SystemExit(f"the measurement in {tree} failed:\n{out.stderr[-2000:]}")
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", required=True, help="the source tree before the change")
    parser.add_argument("--after", default=str(HERE.parent), help="after it (default: this one)")
    parser.add_argument("--algos", nargs="+", default=["hdpg"], choices=[*FAMILY, *ON_POLICY])
    parser.add_argument("--steps", type=int, default=3000, help="timed steps per measurement")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="what a second is (see above)"
    )
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    trees = {"before": Path(args.before).resolve(), "after": Path(args.after).resolve()}
    for name, tree in trees.items():
        if not (tree / "rewdecomp" / "__init__.py").exists():
            parser.error(f"--{name} {tree} holds no rewdecomp package")
    runs = {
        f"{algo}-{name}": (
            lambda r, t=tree, a=algo: measure(t, a, args.steps, args.threads, r, args.clock)
        )
        for algo in args.algos
        for name, tree in trees.items()
    }
    ratios = [(f"{a}-after", f"{a}-before") for a in args.algos]
    run_rounds(
        runs, args.rounds, ratios, args.threads, args.json, f"Hopper-v5 ({args.clock} clock)"
    )


if __name__ == "__main__":
    main()

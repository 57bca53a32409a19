"""Reproduce the paper's MuJoCo table: DDPG, MHDDPG, HDPG, PPO and HD-PPO on Hopper, Walker2d and
HalfCheetah, locally (a pool of worker processes) or on a Ray cluster.

    python examples/mujoco_table.py --budget smoke --out results/smoke
    python examples/mujoco_table.py --budget quick --envs Hopper-v5 --out results/quick
    python examples/mujoco_table.py --budget paper --versions v4 --out results/paper-v4
    python examples/mujoco_table.py --budget paper --ray auto --out /shared/results/paper

Rerunning the same command skips finished runs and resumes interrupted ones; a failed run is
recorded with its error and does not stop the others. The report (table.md, table_*.tex,
runs.csv, runs.json, learning_curves.png, components_*.png) is rewritten at the end.
"""

from __future__ import annotations

import argparse
import sys

from rewdecomp.experiments import BUDGETS, make_grid, run_grid, write_report
from rewdecomp.experiments.grid import ALGOS, ENVS
from rewdecomp.training.registry import algorithm_names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", choices=sorted(BUDGETS), default="smoke")
    parser.add_argument("--out", default=None, help="results folder (default results/BUDGET)")
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=algorithm_names())
    parser.add_argument("--envs", nargs="+", help="env ids (default: the three of --versions)")
    parser.add_argument(
        "--versions",
        choices=sorted(ENVS),
        default="v5",
        help="v5 (default) or v4, the closest to the paper's v3",
    )
    parser.add_argument("--seeds", nargs="+", type=int, help="seeds (default 0..budget seeds-1)")
    parser.add_argument(
        "--workers", type=int, help="local worker processes (default: one per core)"
    )
    parser.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run on a Ray cluster: its address, 'auto', or 'local' to start one here",
    )
    parser.add_argument(
        "--batch-seeds",
        type=int,
        default=1,
        metavar="N",
        help="train up to N seeds of a DDPG- or PPO-family run as one stacked network per worker",
    )
    parser.add_argument("--report-only", action="store_true", help="only rewrite the report")
    args = parser.parse_args(argv)
    budget = BUDGETS[args.budget]
    out = args.out or f"results/{args.budget}"
    envs = args.envs or list(ENVS[args.versions])
    specs = make_grid(budget, args.algos, envs, args.seeds)
    print(f"budget {budget.name}: {budget.description}; {len(specs)} runs into {out}")
    if not args.report_only:
        run_grid(
            specs, out, workers=args.workers, ray_address=args.ray, batch_seeds=args.batch_seeds
        )
    paths = write_report(out, title=f"MuJoCo comparison, budget {budget.name}")
    print(f"report: {paths['markdown']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

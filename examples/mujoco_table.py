"""Reproduce the paper's MuJoCo table: DDPG, MHDDPG, HDPG, PPO and HD-PPO on Hopper, Walker2d and
HalfCheetah, locally (a pool of worker processes) or on a Ray cluster.

    python examples/mujoco_table.py --budget smoke --out results/smoke
    python examples/mujoco_table.py --budget quick --envs Hopper-v5 --out results/quick
    python examples/mujoco_table.py --budget paper --versions v4 --out results/paper-v4
    python examples/mujoco_table.py --budget paper --ray auto --out /shared/results/paper

A variant of a budget: ``--steps N`` gives every run N env steps, ``--set KEY=VALUE ...`` adds
config overrides to every run (after the budget's), for instance the HD-TD3 twin-target choice:

    python examples/mujoco_table.py --budget medium --steps 100000 --envs Hopper-v5 \
        --algos hdtd3 --set twin_target=per_head --out results/hdtd3-per-head

Rerunning the same command skips finished runs and resumes interrupted ones; a folder holding
runs with other settings is refused before anything trains; a failed run is recorded with its
error and does not stop the others. The report (table.md, table_*.tex,
runs.csv, runs.json, learning_curves.png, components_*.png) is rewritten at the end.

Runs finished elsewhere (another machine, or the committed report of a study) count too:
``--import-results docs/results/medium-hopper-v5/runs.json`` writes their records into --out
first, so those runs are skipped and the report holds them beside the new ones.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from rewdecomp.errors import TrainingStoppedError, WriteError, report_stop
from rewdecomp.studies.mujoco_table import BUDGETS, make_grid, run_grid, write_report
from rewdecomp.studies.mujoco_table.grid import ALGOS, ENVS, Budget
from rewdecomp.studies.mujoco_table.merge import import_results
from rewdecomp.training.config import ConfigError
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
        help="train up to N seeds of a run (any family) as one stacked network per worker",
    )
    parser.add_argument("--steps", type=int, help="env steps per run instead of the budget's")
    parser.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="config overrides for every run, after the budget's (e.g. twin_target=per_head)",
    )
    parser.add_argument(
        "--status-every",
        type=float,
        default=300.0,
        metavar="SECONDS",
        help="between finished runs, print the env steps of the runs this often (0: never)",
    )
    parser.add_argument(
        "--import-results",
        nargs="+",
        default=[],
        metavar="RUNS_JSON",
        help="first add the finished runs of these reports (their runs.json: another machine's, "
        "or a committed one) to --out; what --out holds already is kept",
    )
    parser.add_argument("--report-only", action="store_true", help="only rewrite the report")
    parser.add_argument(
        "--title", help='the report\'s heading (default "MuJoCo comparison, budget BUDGET")'
    )
    args = parser.parse_args(argv)
    if args.steps is not None and args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")
    budget = variant(BUDGETS[args.budget], args.steps, args.set)
    out = args.out or f"results/{args.budget}"
    envs = args.envs or list(ENVS[args.versions])
    specs = make_grid(budget, args.algos, envs, args.seeds)
    print(f"budget {budget.name}: {budget.description}; {len(specs)} runs into {out}")
    for source in args.import_results:
        try:
            summary = import_results(source, out)
        except ConfigError as exc:
            print(f"mujoco_table.py: error: {exc}", file=sys.stderr)
            return 2
        print("\n".join(summary.lines(source)))
    if not args.report_only:
        try:
            run_grid(
                specs,
                out,
                workers=args.workers,
                ray_address=args.ray,
                batch_seeds=args.batch_seeds,
                status_every=args.status_every or None,
            )
        except ConfigError as exc:
            print(f"mujoco_table.py: error: {exc}", file=sys.stderr)
            return 2
        except (TrainingStoppedError, WriteError) as exc:
            return report_stop("mujoco_table.py", exc)
    paths = write_report(out, title=args.title or f"MuJoCo comparison, budget {budget.name}")
    print(f"report: {paths['markdown']}")
    return 0


def variant(budget: Budget, steps: int | None, overrides: list[str]) -> Budget:
    """``budget`` with ``steps`` env steps for every run and ``overrides`` added to every run."""
    if steps is None and not overrides:
        return budget
    changes: dict = {"name": f"{budget.name} (variant)"}
    notes = []
    if steps is not None:
        changes.update(off_policy_steps=steps, on_policy_steps=steps)
        notes.append(f"{steps:,} steps per run")
    if overrides:
        changes.update(
            off_policy_overrides=budget.off_policy_overrides + tuple(overrides),
            on_policy_overrides=budget.on_policy_overrides + tuple(overrides),
        )
        notes.append("with " + " ".join(overrides))
    changes["description"] = f"{budget.description}; {', '.join(notes)}"
    return dataclasses.replace(budget, **changes)


if __name__ == "__main__":
    sys.exit(main())

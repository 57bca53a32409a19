"""Choose a trained AIDA policy by the walking goal: every policy a run kept (``--set
keep_policies=true``) on flat-ground trials with seeds disjoint from the benchmark's; the best
is copied to ``<run>/selected.pt`` and the table written to ``<run>/selection.json``.

    python examples/select_policy.py runs/aida-hdpg --trials 50
    python examples/aida_benchmark.py --controllers runs/aida-hdpg/selected.pt --challenges flat

``--criterion push`` gates on that flat selection and ranks the policies that pass by their worst
10 N push direction on held-out seeds (``rewdecomp.studies.aida.push_selection``), writing
``<run>/selected_push.pt`` and ``<run>/selection_push.json``.
"""

from __future__ import annotations

import argparse
import sys

from rewdecomp.studies.aida.push_selection import (
    CONFIRM_PUSH_TRIALS,
    CRITERIA,
    PUSH_SELECTED_NAME,
    PUSH_TRIALS,
    select_robust,
)
from rewdecomp.studies.aida.selection import SELECTED_NAME, SELECTION_SEED, select_policy


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a run folder trained with keep_policies=true")
    parser.add_argument("--trials", type=int, default=50, help="flat trials per policy")
    parser.add_argument(
        "--first-seed",
        type=int,
        default=SELECTION_SEED,
        help=f"first trial seed (default {SELECTION_SEED}; the benchmark uses 0 onwards)",
    )
    parser.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    parser.add_argument(
        "--confirm",
        type=int,
        default=0,
        help="run the N best of the first round again on --confirm-trials fresh trials and "
        "select by those (default 0: no second round)",
    )
    parser.add_argument("--confirm-trials", type=int, default=200)
    parser.add_argument(
        "--criterion",
        default="flat",
        choices=CRITERIA,
        help="flat: flat-ground success; push: flat success as a gate, then the worst 10 N push "
        "direction (needs --confirm >= 1)",
    )
    parser.add_argument(
        "--push-trials", type=int, default=PUSH_TRIALS, help="pushes per direction (push)"
    )
    parser.add_argument(
        "--confirm-push-trials",
        type=int,
        default=CONFIRM_PUSH_TRIALS,
        help="pushes per direction in the second round (push)",
    )
    args = parser.parse_args(argv)
    try:
        if args.criterion == "push":
            result = select_robust(
                args.run,
                args.trials,
                args.confirm,
                args.confirm_trials,
                args.push_trials,
                args.confirm_push_trials,
                args.first_seed,
                args.workers,
            )
        else:
            result = select_policy(
                args.run,
                args.trials,
                args.first_seed,
                args.workers,
                confirm=args.confirm,
                confirm_trials=args.confirm_trials,
            )
    except (FileNotFoundError, ValueError) as exc:
        print(f"select_policy.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"{'step':>9}  success  distance (m)  second round")
    for row in result["policies"]:
        again = ""
        if "confirm_success_rate" in row:
            again = f"  {row['confirm_success_rate']:.2f}, {row['confirm_distance_mean']:.2f} m"
        if "push_worst" in row:
            again += f"  worst 10 N push {row['push_worst']:.2f}"
        if "confirm_push_worst" in row:
            again += f", again {row['confirm_push_worst']:.2f}"
        print(f"{row['step']:>9,}  {row['success_rate']:7.2f}  {row['distance_mean']:12.2f}{again}")
    best = result["selected"]
    name = PUSH_SELECTED_NAME if args.criterion == "push" else SELECTED_NAME
    print(f"selected: step {best['step']:,} ({best['policy']}) -> {args.run}/{name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

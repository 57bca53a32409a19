"""Choose a trained AIDA policy by the walking goal: every policy a run kept (``--set
keep_policies=true``) on flat-ground trials with seeds disjoint from the benchmark's; the best
is copied to ``<run>/selected.pt`` and the table written to ``<run>/selection.json``.

    python examples/select_policy.py runs/aida-hdpg --trials 50
    python examples/aida_benchmark.py --controllers runs/aida-hdpg/selected.pt --challenges flat
"""

from __future__ import annotations

import argparse
import sys

from rewdecomp.studies.aida.selection import SELECTION_SEED, select_policy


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
    args = parser.parse_args(argv)
    try:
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
        print(f"{row['step']:>9,}  {row['success_rate']:7.2f}  {row['distance_mean']:12.2f}{again}")
    best = result["selected"]
    print(f"selected: step {best['step']:,} ({best['policy']}) -> {args.run}/selected.pt")
    return 0


if __name__ == "__main__":
    sys.exit(main())

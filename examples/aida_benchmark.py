"""The paper's AIDA challenges for the controllers given: success rates with 95% intervals,
all trials as JSON, and plots like the paper's figures.

    python examples/aida_benchmark.py --controllers zmp stand \
        --challenges flat push obstacle slope --trials 100 --out results/aida
    python examples/aida_benchmark.py --controllers zmp examples/checkpoints/aida_hdpg_scratch.pt
    python examples/aida_benchmark.py --controllers zmp --challenges --video docs/images
    python examples/aida_benchmark.py --selected docs/results/aida/training/v2_hdpg_s1

``--selected`` runs the selected policy of each records folder (``aida_keep_records.py``)
through every challenge and keeps its trials there (``challenges.csv.gz``, ``challenges.json``);
an interrupted run resumes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rewdecomp.studies.aida.challenges import (
    CHALLENGES,
    Trial,
    display_name,
    merge_trials,
    record_video,
    refresh_tables,
    resolve_controller,
    run_challenges,
    summary_markdown,
    write_report,
)
from rewdecomp.studies.aida.seed_challenges import benchmark_selected


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--controllers",
        nargs="+",
        default=["zmp"],
        help="zmp (the closed-loop ZMP walker), zmp-tall (the same at a 0.27 m pelvis), "
        "zmp-step (its first version), zmp-open, stand, "
        "or checkpoint paths of trained policies; NAME@sole_length=L,sole_width=W runs it on "
        "soles L times as long and W times as wide as the spec's (docs/zmp.md)",
    )
    parser.add_argument(
        "--challenges",
        nargs="*",
        default=["flat", "push", "obstacle", "slope"],
        choices=list(CHALLENGES),
    )
    parser.add_argument("--trials", type=int, default=100, help="trials per setting")
    parser.add_argument(
        "--first-seed", type=int, default=0, help="trial seeds from this one (default 0)"
    )
    parser.add_argument("--out", default="results/aida")
    parser.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    parser.add_argument(
        "--video",
        metavar="DIR",
        help="also render each controller's flat-ground trial to DIR/<controller>.gif",
    )
    parser.add_argument("--video-seed", type=int, default=0, help="the trial seed to render")
    parser.add_argument(
        "--merge",
        nargs="+",
        metavar="DIR",
        help="run nothing: combine the trials.json of earlier --out folders into one at --out",
    )
    parser.add_argument(
        "--selected",
        nargs="+",
        metavar="RECORDS",
        help="run each records folder's selected.pt through --challenges and keep the trials "
        "in the folder (resumable)",
    )
    parser.add_argument(
        "--docs",
        nargs="+",
        metavar="MD",
        default=[],
        help="after the run or merge, refresh the generated tables these Markdown files include "
        "(<!-- table: PATH --> markers, PATH relative to the file's folder), e.g. docs/zmp.md",
    )
    args = parser.parse_args(argv)
    if args.selected:
        for folder in args.selected:
            try:
                rows = benchmark_selected(folder, args.trials, args.workers, args.challenges)
            except FileNotFoundError as exc:
                print(f"aida_benchmark.py: error: {exc}", file=sys.stderr)
                return 2
            print(summary_markdown(rows))
        refresh_docs(args.docs)
        return 0
    if args.merge:
        write_report(merge_trials(args.merge), args.out)
        print((Path(args.out) / "comparison.md").read_text())
        refresh_docs(args.docs)
        return 0
    if args.video:
        for c in map(resolve_controller, args.controllers):
            path = Path(args.video) / f"{display_name(c)}.gif"
            trial = Trial(c, "flat", 0.0, "", args.video_seed)
            r = record_video(trial, path, 320, 240, every=2)
            print(f"{path}: {r['distance']:.2f} m in {r['time']:.1f} s, fell: {r['fell']}")
    if args.challenges:
        run_challenges(
            args.controllers,
            args.challenges,
            args.trials,
            args.out,
            args.workers,
            first_seed=args.first_seed,
        )
        print((Path(args.out) / "summary.md").read_text())
    refresh_docs(args.docs)
    return 0


def refresh_docs(paths: list[str]) -> None:
    """Fill the generated-table blocks of each Markdown file from the files they name."""
    for path in paths:
        refresh_tables(path)
        print(f"{path}: tables refreshed")


if __name__ == "__main__":
    sys.exit(main())

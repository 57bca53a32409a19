"""The AIDA comparison over seeds in one command: for each learner and seed, train on
AidaWalk-v2 (800k steps, a policy kept every 25k), select one policy on held-out flat
trials, keep the run's records and run the selected policy through every challenge; then
regenerate docs/results/aida/v2_runs.md. Every stage resumes, and a landed seed is skipped.
``--reward v3`` does the same on AidaWalk-v3 (folders ``v3-...``, records ``v3_...``, the
report v3_runs.md). ``--start zmp`` (beyond the paper, the DDPG family) starts each run from
the closed-loop ZMP walker's demonstrations (300k steps, actions of the stand pose ± 1.3 rad;
folders ``zmp_v3-...``, records ``zmp_v3_...``). ``--select push`` (beyond the paper) selects each
run's policy by its worst 10 N push direction among those that walk straight on flat ground,
from the same run folders (records ``zmp_v3_push_...``, the report zmp_v3_push_runs.md).
``--sharpness 4`` (beyond the paper, HDPG from the ZMP walker) trains with the weights' sharpness
β = 4 (folders ``zmp_v3_b4-...``, records ``zmp_v3_b4_...``, the report zmp_v3_b4_runs.md,
which compares it with the constant-weight learners' runs). ``--train-pushes`` (beyond the paper,
from the ZMP walker) pushes the pelvis at random while training (one 6-14 N push per episode
in one of the four directions: ``train_aida.py --train-pushes benchmark``; folders
``zmp_v3_pt-...``, records ``zmp_v3_pt_...``, the report zmp_v3_pt_runs.md, which sets each
learner beside its runs without the pushes).

    python examples/aida_comparison.py --algos hdsac --seeds 0 1 2 3 4
    python examples/aida_comparison.py --algos ddpg mhddpg hdpg --seeds 0 --dry-run
    python examples/aida_comparison.py --reward v3 --algos hdsac --seeds 0
    python examples/aida_comparison.py --reward v3 --start zmp --algos hdpg mhddpg --seeds 0
    python examples/aida_comparison.py --reward v3 --start zmp --select push --algos hdpg --seeds 0

One process at a time, one core: run two of these (different seeds) on two cores.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from rewdecomp.studies.aida.comparison import (
    CRITERIA,
    REWARDS,
    STARTS,
    ZMP_START_ALGOS,
    Protocol,
    plan,
    records_folder,
    standard_protocol,
)
from rewdecomp.studies.aida.training_report import V2_ALGOS, V2_SEEDS
from rewdecomp.studies.aida.zmp_start_report import dynamic_weights

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results" / "aida"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", default=list(V2_ALGOS), choices=V2_ALGOS)
    parser.add_argument("--seeds", nargs="+", type=int, default=list(V2_SEEDS))
    parser.add_argument("--runs", type=Path, default=Path("runs/aida-v2"), help="run folders")
    parser.add_argument(
        "--records",
        type=Path,
        default=RESULTS / "training",
        help="where each run's records land (default docs/results/aida/training)",
    )
    parser.add_argument("--workers", type=int, default=1, help="for selection and challenges")
    parser.add_argument(
        "--reward", default="v2", choices=REWARDS, help="the AIDA variant to train on"
    )
    parser.add_argument(
        "--start",
        default="scratch",
        choices=STARTS,
        help="scratch: the paper's; zmp: from the closed-loop ZMP walker's demonstrations",
    )
    parser.add_argument(
        "--select",
        default="flat",
        choices=CRITERIA,
        help="flat: by flat-ground success; push: that as a gate, then the worst 10 N push "
        "direction on held-out seeds",
    )
    parser.add_argument(
        "--sharpness",
        type=float,
        default=1.0,
        help="the weights' sharpness beta (weight_sharpness; 1: the paper's m_k), for HDPG from "
        "the ZMP walker",
    )
    parser.add_argument(
        "--train-pushes",
        action="store_true",
        help="push the pelvis at random while training (train_aida.py --train-pushes "
        "benchmark), for the runs from the ZMP walker",
    )
    parser.add_argument("--dry-run", action="store_true", help="print the pending commands only")
    quick = parser.add_argument_group("a quick look (its records are not the comparison's)")
    quick.add_argument("--steps", type=int, help="default: 800,000 (300,000 from the ZMP walker)")
    quick.add_argument("--every", type=int, default=Protocol.every)
    quick.add_argument("--select-trials", type=int, default=Protocol.select_trials)
    quick.add_argument("--confirm", type=int, default=Protocol.confirm)
    quick.add_argument("--confirm-trials", type=int, default=Protocol.confirm_trials)
    quick.add_argument("--bench-trials", type=int, default=Protocol.bench_trials)
    quick.add_argument("--challenges", nargs="+", default=[], help="default: all")
    quick.add_argument(
        "--train-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="one more argument for train_aida.py (repeat), e.g. --train-arg=--duration=2",
    )
    args = parser.parse_args(argv)
    if args.start == "zmp" and not set(args.algos) <= set(ZMP_START_ALGOS):
        parser.error(
            "--start zmp needs learners with a deterministic actor "
            f"({', '.join(ZMP_START_ALGOS)}), got {', '.join(args.algos)}"
        )
    if args.select == "push" and args.start != "zmp":
        parser.error("--select push is for the runs started from the ZMP walker (--start zmp)")
    if args.sharpness != 1.0 and (args.start != "zmp" or not all(map(dynamic_weights, args.algos))):
        parser.error("--sharpness is an arm of HDPG from the ZMP walker (--start zmp --algos hdpg)")
    if args.train_pushes and args.start != "zmp":
        parser.error("--train-pushes is an arm of the runs from the ZMP walker (--start zmp)")
    standard = standard_protocol(args.reward, args.start, args.select)
    try:
        protocol = Protocol(
            steps=standard.steps if args.steps is None else args.steps,
            every=args.every,
            select_trials=args.select_trials,
            confirm=args.confirm,
            confirm_trials=args.confirm_trials,
            bench_trials=args.bench_trials,
            challenges=tuple(args.challenges),
            workers=args.workers,
            train_extra=tuple(args.train_arg),
            reward=args.reward,
            start=args.start,
            select=args.select,
            sharpness=args.sharpness,
            train_pushes=args.train_pushes,
        )
    except ValueError as exc:
        parser.error(str(exc))
    default_records = args.records.resolve() == (RESULTS / "training").resolve()
    if default_records and not protocol.is_the_comparisons:
        parser.error(
            "a quick look (other steps, trials or train arguments) needs its own --records "
            "folder: docs/results/aida/training holds the comparison's runs only"
        )
    for algo, seed, stages in plan(protocol, args.algos, args.seeds, args.runs, args.records):
        if not stages:
            dest = records_folder(args.records, algo, seed, protocol.label)
            print(f"{algo} seed {seed}: landed ({dest})", flush=True)
        for stage in stages:
            command = [sys.executable, str(ROOT / stage.argv[0]), *stage.argv[1:]]
            print(f"{algo} seed {seed}: {stage.name}: {' '.join(stage.argv)}", flush=True)
            if args.dry_run:
                continue
            start = time.monotonic()
            code = subprocess.run(command).returncode
            if code != 0:
                print(
                    f"aida_comparison.py: error: {stage.name} of {algo} seed {seed} exited with "
                    f"{code}; rerun the same command to resume",
                    file=sys.stderr,
                )
                return code
            print(f"{algo} seed {seed}: {stage.name} done in {time.monotonic() - start:.0f} s")
    if default_records and not args.dry_run:
        from rewdecomp.studies.aida.reward_returns import V3_ENV
        from rewdecomp.studies.aida.reward_returns import main as returns
        from rewdecomp.studies.aida.training_report import main as report
        from rewdecomp.studies.aida.training_report import report_name
        from rewdecomp.studies.aida.zmp_start_report import write_reports as zmp_reports

        returns(["--results", str(RESULTS)])
        returns(["--results", str(RESULTS), "--reward", V3_ENV])
        report([str(RESULTS)])
        zmp_reports(str(RESULTS))
        name = report_name(protocol.label)  # zmp_v3_runs.md for the ZMP start on v3
        print(f"{RESULTS / name} regenerated")
    return 0


if __name__ == "__main__":
    sys.exit(main())

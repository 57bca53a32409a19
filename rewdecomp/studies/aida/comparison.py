"""The comparison over seeds as stages: for one learner and seed, what is left of train,
select, keep and benchmark, each as the example command that does it.

    for stage in pending_stages(Protocol(), "hdpg", 0, Path("runs/aida-v2"), RECORDS):
        print(stage.name, " ".join(stage.argv))

``Protocol(reward="v3")`` runs the same protocol on ``rewdecomp/AidaWalk-v3``, its folders
named ``v3-...`` and ``v3_...`` beside v2's. ``standard_protocol("v3", start="zmp")`` is the
ZMP-start arm (beyond the paper: training_report's ``ZMP_START_*``), its folders named
``zmp_v3-...`` and ``zmp_v3_...``. ``select="push"`` selects each run's policy by the push
selection instead (``rewdecomp.studies.aida.push_selection``, beyond the paper) from the same
run folders, its records ``<label>_push_...`` beside the flat selection's. ``sharpness=4.0``
(the ZMP start's HDPG, beyond the paper) trains with the weights' sharpness β = 4
(``weight_sharpness``), in folders ``zmp_v3_b4-...`` and ``zmp_v3_b4_...``; ``train_pushes=True``
(the ZMP start, beyond the paper) trains under random pushes on the pelvis (``--train-pushes
benchmark``), in folders ``zmp_v3_pt-...`` and ``zmp_v3_pt_...``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from rewdecomp.studies.aida.push_selection import CRITERIA, PUSH_SELECTION_NAME
from rewdecomp.studies.aida.seed_challenges import REWARDS, SUMMARY_FILE, variant_id
from rewdecomp.studies.aida.selection import SELECTION_NAME
from rewdecomp.studies.aida.training_report import (
    V2_ACTION_SCALE,
    V2_BENCH_TRIALS,
    V2_BUDGET,
    V2_CONFIRM,
    V2_CONFIRM_TRIALS,
    V2_EVERY,
    V2_SELECT_TRIALS,
    ZMP_START_ACTION_SCALE,
    ZMP_START_ALGOS,
    ZMP_START_ARGS,
    ZMP_START_BUDGET,
    ZMP_START_SETS,
    v2_sets,
)
from rewdecomp.studies.aida.zmp_start_report import Arm, dynamic_weights
from rewdecomp.studies.aida.zmp_start_report import label as zmp_label

#: How a run starts: "scratch" (the paper's: random actions) or "zmp" (from the ZMP walker).
STARTS = ("scratch", "zmp")


@dataclass(frozen=True)
class Protocol:
    """The comparison's settings; the defaults are the committed runs' (training_report's
    ``V2_*``, which v2_runs.md states). Smaller values make a quick look, whose records are
    not the comparison's. ``reward`` names the AIDA variant trained on ("v2": the committed
    runs'; "v3"); ``start`` how the runs start (:data:`STARTS`; the ZMP start's own defaults
    are :func:`standard_protocol`'s)."""

    steps: int = V2_BUDGET
    every: int = V2_EVERY
    select_trials: int = V2_SELECT_TRIALS
    confirm: int = V2_CONFIRM
    confirm_trials: int = V2_CONFIRM_TRIALS
    bench_trials: int = V2_BENCH_TRIALS
    challenges: tuple[str, ...] = ()
    workers: int = 1
    train_extra: tuple[str, ...] = ()
    reward: str = "v2"
    start: str = "scratch"
    select: str = "flat"
    sharpness: float = 1.0
    train_pushes: bool = False

    def __post_init__(self) -> None:
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {self.reward!r}")
        if self.start not in STARTS:
            raise ValueError(f"start must be one of {STARTS}, got {self.start!r}")
        if self.select not in CRITERIA:
            raise ValueError(f"select must be one of {CRITERIA}, got {self.select!r}")
        if self.select == "push" and self.start != "zmp":
            raise ValueError("the push selection is for the runs from the ZMP walker (start='zmp')")
        if not (math.isfinite(self.sharpness) and self.sharpness > 0):
            raise ValueError(f"sharpness must be a positive number, got {self.sharpness!r}")
        if self.sharpness != 1.0 and self.start != "zmp":
            raise ValueError("another weight sharpness is an arm of the ZMP start (start='zmp')")
        if self.train_pushes and self.start != "zmp":
            raise ValueError("pushes in training are an arm of the ZMP start (start='zmp')")

    @property
    def is_the_comparisons(self) -> bool:
        standard = standard_protocol(self.reward, self.start, self.select)
        arm = {"sharpness": self.sharpness, "train_pushes": self.train_pushes}
        return self == replace(standard, workers=self.workers, **arm)

    @property
    def arm(self) -> Arm:
        return Arm(self.sharpness, self.train_pushes)

    @property
    def train_label(self) -> str:
        """The run folders' label: the reward ("v2"), prefixed ``zmp_`` for the ZMP start (and
        suffixed by its arm: ``_b<sharpness>`` for another weight sharpness, ``zmp_v3_b4``;
        ``_pt`` for pushes in training)."""
        if self.start == "scratch":
            return self.reward
        return zmp_label(self.reward, arm=self.arm)

    @property
    def label(self) -> str:
        """The records' label: :attr:`train_label`, suffixed ``_push`` for the push selection."""
        if self.start == "scratch":
            return self.reward
        return zmp_label(self.reward, self.select, self.arm)


def standard_protocol(reward: str = "v2", start: str = "scratch", select: str = "flat") -> Protocol:
    """The committed runs' protocol on ``reward`` from ``start`` (the ZMP start trains
    ``ZMP_START_BUDGET`` steps), their policies chosen by ``select``."""
    steps = V2_BUDGET if start == "scratch" else ZMP_START_BUDGET
    return Protocol(steps=steps, reward=reward, start=start, select=select)


@dataclass(frozen=True)
class Stage:
    """One step of one run: ``argv`` is an example script and its arguments."""

    name: str
    argv: list[str]


def run_folder(runs: Path, algo: str, seed: int, label: str = "v2") -> Path:
    """Where a run trains (checkpoints, kept policies, logs): ``runs/<label>-<algo>-s<seed>``
    (``label``: :attr:`Protocol.label`)."""
    return runs / f"{label}-{algo}-s{seed}"


def records_folder(records: Path, algo: str, seed: int, label: str = "v2") -> Path:
    """Where a run's records land: ``records/<label>_<algo>_s<seed>`` (training_report reads
    the v2 and v3 ones)."""
    return records / f"{label}_{algo}_s{seed}"


def train_argv(protocol: Protocol, algo: str, seed: int, run: Path) -> list[str]:
    """examples/train_aida.py's arguments for one run (the same command resumes it)."""
    every, zmp = str(protocol.every), protocol.start == "zmp"
    if zmp and algo not in ZMP_START_ALGOS:
        raise ValueError(
            f"the ZMP start needs a learner with a deterministic actor {ZMP_START_ALGOS}, "
            f"not {algo}"
        )
    if protocol.sharpness != 1.0 and not dynamic_weights(algo):
        raise ValueError(f"the weight sharpness needs a learner with dynamic weights, not {algo}")
    sharp = [f"weight_sharpness={protocol.sharpness:g}"] if protocol.sharpness != 1.0 else []
    pushes = ["--train-pushes", "benchmark"] if protocol.train_pushes else []
    scale = ZMP_START_ACTION_SCALE if zmp else V2_ACTION_SCALE
    return [
        "examples/train_aida.py",
        "--algo", algo, "--seed", str(seed), "--steps", str(protocol.steps),
        "--action-scale", f"{scale:g}",
        "--eval-every", every, "--checkpoint-every", every,
        "--set", *v2_sets(algo), *(ZMP_START_SETS if zmp else ()), *sharp,
        "--out", str(run), "--no-progress",
        *([] if protocol.reward == "v2" else ["--env", variant_id(protocol.reward)]),
        *(ZMP_START_ARGS if zmp else ()),
        *pushes,
        *protocol.train_extra,
    ]  # fmt: skip


def _trained_steps(run: Path) -> int:
    metrics = run / "metrics.json"
    if not metrics.exists():
        return 0
    return int(json.loads(metrics.read_text()).get("num_steps", 0))


def pending_stages(
    protocol: Protocol, algo: str, seed: int, runs: Path, records: Path
) -> list[Stage]:
    """The stages one run still needs, in order: none once its records hold the challenge
    summary; only the challenges (which resume) when the records hold a selected policy and
    the run folder is gone; otherwise training (until ``protocol.steps``), the selection
    (unless its ``selection.json`` is there), keeping the records, and every challenge."""
    run = run_folder(runs, algo, seed, protocol.train_label)
    dest = records_folder(records, algo, seed, protocol.label)
    push = protocol.select == "push"
    bench = ["examples/aida_benchmark.py", "--selected", str(dest)]
    bench += ["--trials", str(protocol.bench_trials), "--workers", str(protocol.workers)]
    if protocol.challenges:
        bench += ["--challenges", *protocol.challenges]
    if (dest / SUMMARY_FILE).exists():
        return []
    if (dest / "selected.pt").exists() and not run.exists():
        return [Stage("bench", bench)]
    stages = []
    if _trained_steps(run) < protocol.steps:
        stages.append(Stage("train", train_argv(protocol, algo, seed, run)))
    if stages or not (run / (PUSH_SELECTION_NAME if push else SELECTION_NAME)).exists():
        select = ["examples/select_policy.py", str(run), "--trials", str(protocol.select_trials)]
        select += ["--confirm", str(protocol.confirm)]
        select += ["--confirm-trials", str(protocol.confirm_trials)]
        select += ["--criterion", "push"] if push else []
        stages.append(Stage("select", [*select, "--workers", str(protocol.workers)]))
    keep = ["examples/aida_keep_records.py", str(run), str(dest)]
    stages.append(Stage("keep", [*keep, *(["--selection", "push"] if push else [])]))
    stages.append(Stage("bench", bench))
    return stages


def plan(
    protocol: Protocol,
    algos: Sequence[str],
    seeds: Sequence[int],
    runs: Path,
    records: Path,
) -> list[tuple[str, int, list[Stage]]]:
    """Every (learner, seed) in order with its pending stages (empty: landed)."""
    return [(a, s, pending_stages(protocol, a, s, runs, records)) for a in algos for s in seeds]

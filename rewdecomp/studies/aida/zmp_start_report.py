"""The report of the runs started from the ZMP walker (beyond the paper): docs/results/aida/
zmp_<reward>_runs.md for each reward with a landed run (``examples/aida_comparison.py --start
zmp`` lands them and writes it), and zmp_<reward>_push_runs.md for the same runs' policies
chosen by the push selection (``--select push``, ``rewdecomp.studies.aida.push_selection``);
zmp_<reward>_b<β>_runs.md (and ``_push``) for HDPG trained with the weight sharpness β
(``--sharpness``), zmp_<reward>_pt_runs.md (and ``_push``) for learners trained under random
pushes (``--train-pushes``): the arms (:class:`Arm`) beyond the paper's form.

    python -m rewdecomp.studies.aida.zmp_start_report [RESULTS]

The runs follow the comparison's protocol (kept policies, selection, 100 challenge trials per
setting) from another start; :func:`start_rows` states every setting that differs from the
comparison's, from the constants the driver trains with.
"""

from __future__ import annotations

import argparse
import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rewdecomp.envs.push_training import RandomPushes
from rewdecomp.studies.aida.push_selection import (
    CONFIRM_PUSH_TRIALS,
    CRITERIA,
    PUSH_CRITERION,
    PUSH_SEED,
    PUSH_TRIALS,
)
from rewdecomp.studies.aida.seed_challenges import (
    REWARDS,
    challenge_lines,
    comparison_runs,
    flat_failure_lines,
    learner_headline,
    learner_table,
    read_challenge_summary,
    seed_figures,
    seed_figures_by_algo,
    variant_id,
)
from rewdecomp.studies.aida.stats import difference_cells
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
    landed_table,
    report_name,
    v2_rise_lines,
    v2_seed_summary,
    v2_weight_lines,
)
from rewdecomp.training.checkpoint import write_text_atomic

#: The pairs of learners compared over seeds: the weights' question first.
ZMP_START_PAIRS = (("mhddpg", "hdpg"), ("ddpg", "mhddpg"), ("ddpg", "hdpg"))


@dataclass(frozen=True)
class Arm:
    """How the ZMP start's runs train beyond its own form: the weights' sharpness β
    (``weight_sharpness``, HDPG; 1 the paper's m_k) and random pushes on the pelvis while
    training (``--train-pushes benchmark``: :class:`rewdecomp.envs.push_training.RandomPushes`'
    defaults)."""

    sharpness: float = 1.0
    pushes: bool = False

    @property
    def suffix(self) -> str:
        """The labels' suffix: "" for the ZMP start's form, ``_b4`` for β = 4, ``_pt`` for
        pushes in training (``_b4_pt`` for both)."""
        sharp = "" if self.sharpness == 1.0 else f"_b{self.sharpness:g}"
        return sharp + ("_pt" if self.pushes else "")

    @property
    def options(self) -> str:
        """examples/aida_comparison.py's options for the arm."""
        sharp = f" --sharpness {self.sharpness:g}" if self.sharpness != 1.0 else ""
        return sharp + (" --train-pushes" if self.pushes else "")


#: The ZMP start's own form: the paper's m_k, no pushes in training.
BASE = Arm()


def label(reward: str, select: str = "flat", arm: Arm = BASE) -> str:
    """The records' label (folders ``training/<label>_*``): ``"zmp_v3"`` for v3,
    ``"zmp_v3_push"`` for its push selection, ``"zmp_v3_b4"`` and ``"zmp_v3_b4_push"`` for the
    weight sharpness β = 4, ``"zmp_v3_pt"`` and ``"zmp_v3_pt_push"`` for pushes in training."""
    return f"zmp_{reward}{arm.suffix}" + ("_push" if select == "push" else "")


def dynamic_weights(algo: str) -> bool:
    """Whether ``algo``'s weights m_k adapt (its preset's ``weights`` is "dynamic"): the
    learners a weight sharpness applies to."""
    from rewdecomp.training.registry import algorithm_class

    return algorithm_class(algo).PRESET.get("weights") == "dynamic"


def landed_arms(results: str | os.PathLike[str], reward: str) -> list[Arm]:
    """The arms other than :data:`BASE` with landed records on ``reward``, sharpness first."""
    pattern = re.compile(rf"zmp_{re.escape(reward)}(?:_b([0-9.]+))?(_pt)?(?:_push)?_[a-z0-9]+_s\d+")
    found = {
        Arm(float(m.group(1) or 1.0), bool(m.group(2)))
        for p in (Path(results) / "training").glob(f"zmp_{reward}_*")
        if (m := pattern.fullmatch(p.name))
    }
    return sorted(found - {BASE}, key=lambda arm: (arm.pushes, arm.sharpness))


def _algo(run: Path) -> str:
    return json.loads((run / "config.json").read_text())["algo"]


def arm_runs(
    results: str | os.PathLike[str], reward: str, select: str, arm: Arm = BASE
) -> list[Path]:
    """The runs of one report: the label's, and for a sharpness arm also the constant-weight
    learners' runs of the ZMP start's form (what the sharpened HDPG is compared with; β does
    not change them). An arm with pushes in training is compared with its own learners' runs
    without them apart (:func:`pushes_lines`)."""
    runs = comparison_runs(results, label(reward, select, arm))
    if arm.sharpness != 1.0 and not arm.pushes:
        runs += [
            r
            for r in comparison_runs(results, label(reward, select))
            if not dynamic_weights(_algo(r))
        ]
    return runs


def _arg(name: str) -> str:
    return ZMP_START_ARGS[ZMP_START_ARGS.index(name) + 1]


def train_pushes_text() -> str:
    """The pushes in training (``--train-pushes benchmark``) in words."""
    pushes = RandomPushes()
    return (
        f"{pushes.count} per episode ({pushes.probability:.0%} of episodes), "
        f"{pushes.force[0]:g}-{pushes.force[1]:g} N, {' / '.join(pushes.directions)}, "
        f"{pushes.duration:g} s, starting within {pushes.window[0]:g}-{pushes.window[1]:g} s "
        "(`--train-pushes benchmark`)"
    )


def start_rows(select: str = "flat", arm: Arm = BASE) -> list[tuple[str, str, str]]:
    """(setting, the comparison's, the ZMP start's) for every setting the start (and the push
    selection, with ``select`` "push", and the ``arm``) changes."""
    demos = (
        f"{int(_arg('--demos')):,} steps of the closed-loop walker (`{_arg('--demo-walker')}`, "
        f"action noise σ {_arg('--demo-noise')}) in the replay buffer; the actor behaviour-"
        f"cloned on them ({_arg('--bc-epochs')} epochs), the critic pretrained "
        f"({int(_arg('--critic-pretrain')):,} updates)"
    )
    rows = [
        ("start", "10,000 steps of random actions", demos),
        (
            "action_scale",
            f"stand pose ± {V2_ACTION_SCALE:g} rad",
            f"± {ZMP_START_ACTION_SCALE:g} rad",
        ),
        ("steps", f"{V2_BUDGET:,}", f"{ZMP_START_BUDGET:,}"),
    ]
    for item in ZMP_START_SETS:
        key, value = item.split("=")
        rows.append((key, "0", value))
    if select == "push":
        pushes = (
            f"{PUSH_CRITERION}; {PUSH_TRIALS} pushes per direction (seeds {PUSH_SEED}-"
            f"{PUSH_SEED + PUSH_TRIALS - 1}) for every policy through the gate, the "
            f"{V2_CONFIRM} best {CONFIRM_PUSH_TRIALS} more (seeds {PUSH_SEED + PUSH_TRIALS}-"
            f"{PUSH_SEED + PUSH_TRIALS + CONFIRM_PUSH_TRIALS - 1}) and {V2_CONFIRM_TRIALS} flat "
            "trials, the best worst direction of those that still walk straight"
        )
        rows.append(("selection", "flat-ground success (a straight walk)", pushes))
    if arm.sharpness != 1.0:
        rows.append(
            (
                "weight_sharpness",
                "1 (the paper's m_k)",
                f"{arm.sharpness:g} (HDPG; MHDDPG has none)",
            )
        )
    if arm.pushes:
        rows.append(
            ("pushes in training", "none (the pelvis CoM randomised only)", train_pushes_text())
        )
    return rows


#: The benchmark's summary (docs/results/aida/benchmark), whose ZMP walker the learners' table
#: sets beside them.
BENCHMARK_SUMMARY = Path("benchmark") / "summary.json"
TEACHER = "zmp"


def teacher_rows(results: str | os.PathLike[str]) -> dict[str, list[dict]]:
    """The ZMP walker's summary rows in the benchmark's results (none before it has run)."""
    path = Path(results) / BENCHMARK_SUMMARY
    if not path.exists():
        return {}
    rows = [r for r in json.loads(path.read_text()) if r["controller"] == TEACHER]
    return {"zmp walker": rows} if rows else {}


def headline_lines(
    results: str | os.PathLike[str], runs: Sequence[Path], spread: bool = False
) -> list[str]:
    """The benchmark's headline settings for the ZMP walker and each learner of ``runs`` (mean
    over seeds; ``spread``: ± sd): :func:`.seed_challenges.learner_headline`."""
    return learner_headline(runs, ZMP_START_ALGOS, teacher_rows(results), spread)


def paired_runs(
    results: str | os.PathLike[str], mine: str, theirs: str
) -> list[tuple[Path, list[dict], Path, list[dict]]]:
    """The runs of label ``mine`` whose same learner and seed under label ``theirs`` has landed,
    both with their challenge trials: (run, its summary rows, the other run, its rows)."""
    others = {p.name.removeprefix(theirs): p for p in comparison_runs(results, theirs)}
    pairs = []
    for run in comparison_runs(results, mine):
        other = others.get(run.name.removeprefix(mine))
        rows, other_rows = read_challenge_summary(run), other and read_challenge_summary(other)
        if rows is not None and other_rows:
            pairs.append((run, rows, other, other_rows))
    return pairs


def selection_change_lines(
    results: str | os.PathLike[str], reward: str, arm: Arm = BASE
) -> list[str]:
    """Per run with both selections' challenge trials: the step each selection chose and the
    benchmark's worst 10 N direction, flat and obstacle 0.6 cm rates of each pick."""
    mine = label(reward, "push", arm)
    lines = []
    for folder, rows, other, others in paired_runs(results, mine, label(reward, "flat", arm)):
        cells = []
        for where, summary in ((other, others), (folder, rows)):
            chosen = json.loads((where / "selection.json").read_text())["selected"]
            fig = seed_figures(summary)
            cells += [f"{chosen['step'] / 1000:g}k", f"{fig['worst 10 N']:.2f}"]
            cells += [f"{fig['flat']:.2f}", f"{fig['obstacle 0.6 cm']:.2f}"]
        picked = json.loads((folder / "selection.json").read_text())["selected"]
        cells.append(
            f"{picked['confirm_push_worst']:.2f}" if "confirm_push_worst" in picked else "-"
        )
        lines.append(f"| {folder.name.removeprefix(mine + '_')} | {' | '.join(cells)} |")
    if not lines:
        return []
    head = "| run | flat selection: step | worst 10 N | flat | obstacle 0.6 cm | "
    head += "push selection: step | worst 10 N | flat | obstacle 0.6 cm | "
    head += "its selection trials: worst 10 N |"
    return [
        "",
        "The same runs under the two selections (benchmark trials, seeds 0-99; the last column: "
        f"the push pick's worst direction in its {CONFIRM_PUSH_TRIALS} second-round pushes per "
        "direction, seeds held out from the benchmark's):",
        "",
        head,
        "|---|" + "---|" * 9,
        *lines,
    ]


def pushes_lines(results: str | os.PathLike[str], reward: str, select: str, arm: Arm) -> list[str]:
    """For an arm with pushes in training: each of its learners beside the same learners' runs
    without the pushes (the arm's other settings, the same selection), and for a learner with
    two seeds or more on both sides the differences over seeds."""
    if not arm.pushes:
        return []
    without = Arm(arm.sharpness)
    mine = seed_figures_by_algo(comparison_runs(results, label(reward, select, arm)))
    theirs = seed_figures_by_algo(comparison_runs(results, label(reward, select, without)))
    algos = [a for a in ZMP_START_ALGOS if a in mine and a in theirs]
    if not algos:
        return []
    pushed = {f"{a} (pushes in training)": mine[a] for a in algos}
    table = learner_table(
        {**pushed, **theirs}, [n for a in algos for n in (f"{a} (pushes in training)", a)]
    )
    lines = [
        "",
        "Against the same learners trained without the pushes "
        f"(`training/{label(reward, select, without)}_*`, mean ± sd over seeds):",
        "",
        *table,
    ]
    lines += _same_seed_lines(results, reward, select, arm)
    compared = [a for a in algos if len(mine[a]) >= 2 and len(theirs[a]) >= 2]
    if compared:
        lines += [
            "",
            "With pushes in training − without, over seeds (its 95% bootstrap interval and the "
            "two-sided permutation p with the smallest p the seed counts allow):",
            "",
            "| learner | flat | interval | p (smallest) | worst 10 N | interval | p (smallest) "
            "| seeds |",
            "|---|" + "---|" * 7,
        ]
        for a in compared:
            cells = []
            for key in ("flat", "worst 10 N"):
                cells += difference_cells(
                    [s[key] for s in theirs[a]], [s[key] for s in mine[a]], 2, interval=True
                )
            lines.append(f"| {a} | {' | '.join(cells)} | {len(mine[a])} / {len(theirs[a])} |")
    return lines


def _same_seed_lines(
    results: str | os.PathLike[str], reward: str, select: str, arm: Arm
) -> list[str]:
    """Per run of the pushes arm with its challenge trials: the same learner and seed without the
    pushes beside it, worst 10 N direction and flat success of each."""
    mine = label(reward, select, arm)
    rows = []
    for run, pushed, _, plain in paired_runs(
        results, mine, label(reward, select, Arm(arm.sharpness))
    ):
        a, b = seed_figures(plain), seed_figures(pushed)
        cells = [
            f"{a['worst 10 N']:.2f}",
            f"{b['worst 10 N']:.2f}",
            f"{a['flat']:.2f}",
            f"{b['flat']:.2f}",
        ]
        rows.append(f"| {run.name.removeprefix(mine + '_')} | {' | '.join(cells)} |")
    if not rows:
        return []
    return [
        "",
        "The same learner and seed with and without the pushes in training:",
        "",
        "| run | worst 10 N: without | with | flat: without | with |",
        "|---|---|---|---|---|",
        *rows,
    ]


def zmp_start_markdown(
    results: str | os.PathLike[str],
    reward: str = "v3",
    select: str = "flat",
    arm: Arm = BASE,
) -> str:
    """docs/results/aida/zmp_<reward>_runs.md (``select`` "push": zmp_<reward>_push_runs.md;
    an ``arm``: zmp_<reward><arm.suffix>_runs.md, a sharpness arm's HDPG runs beside the
    constant-weight learners' runs, a pushes arm's beside its learners' runs without them):
    the start's settings, the runs that have landed, the seeds' summary, the band the weights
    m_k moved in, when each component rose, the challenge tables and the between-learner
    tests; for the push selection also each run's picks under both selections."""
    name = label(reward, select, arm)
    criterion = " --criterion push" if select == "push" else ""
    options = (" --select push" if select == "push" else "") + arm.options
    shared = ""
    if arm.sharpness != 1.0 and not arm.pushes:
        shared = f", and the constant-weight learners' under `training/{label(reward, select)}_*`"
    lines = [
        "<!-- generated by python -m rewdecomp.studies.aida.zmp_start_report -->",
        "",
        f"Learners {', '.join(ZMP_START_ALGOS)} started from the ZMP walker (beyond the paper) on "
        f"`{variant_id(reward)}` and the benchmark robot (18 x 7 cm soles), pelvis CoM ±1.5 cm; "
        f"`python examples/aida_comparison.py --reward {reward} --start zmp"
        f"{options}`. Otherwise the "
        f"comparison's protocol ({reward}_runs.md or v2_runs.md: its learners' settings, a "
        f"policy kept every {V2_EVERY:,} steps, `examples/select_policy.py RUN --trials "
        f"{V2_SELECT_TRIALS} --confirm {V2_CONFIRM} --confirm-trials {V2_CONFIRM_TRIALS}"
        f"{criterion}`, "
        f"{V2_BENCH_TRIALS} trials per challenge setting).",
        "",
        "Settings that differ from the comparison's:",
        "",
        "| setting | the comparison's | the ZMP start's |",
        "|---|---|---|",
        *(f"| {key} | {theirs} | {ours} |" for key, theirs, ours in start_rows(select, arm)),
        "",
        f"Runs that have landed (records under `training/{name}_*`{shared}):",
        "",
    ]
    runs = arm_runs(results, reward, select, arm)
    if not runs:
        return "\n".join([*lines, "(none yet)"]) + "\n"
    demos = []
    for folder in runs:
        if (folder / "demos.json").exists():
            record = json.loads((folder / "demos.json").read_text())
            demos.append(
                f"- {folder.name}: {record['episodes']} demonstration episodes, "
                f"{record['falls']} falls, behaviour-cloning loss {record['bc_loss_first']:.4f} → "
                f"{record['bc_loss_last']:.4f}"
            )
    body = [
        *landed_table(runs),
        *(["", "The demonstrations:", "", *demos] if demos else []),
        *v2_seed_summary(runs),
        *v2_weight_lines(runs),
        *v2_rise_lines(runs),
        *challenge_lines(runs, ZMP_START_ALGOS, ZMP_START_PAIRS),
        *pushes_lines(results, reward, select, arm),
        *flat_failure_lines(runs, ZMP_START_ALGOS),
        "",
        "The benchmark's headline settings (the README's; 100 trials per setting, sideward: left "
        "and right pooled), the ZMP walker the learners started from beside each learner's "
        "success rates (mean ± sd over seeds):",
        "",
        *headline_lines(results, runs, spread=True),
        *(selection_change_lines(results, reward, arm) if select == "push" else []),
    ]
    return "\n".join([*lines, *body]) + "\n"


def summary_markdown(
    results: str | os.PathLike[str],
    reward: str = "v3",
    select: str = "flat",
    arm: Arm = BASE,
) -> str:
    """<label>_summary.md: the report's per-learner challenge table alone (the README's): per
    learner over seeds, the mean ± sd of the success rates in the benchmark's trials (worst
    10 N: the lowest of the four directions) and the seeds that meet the goal (flat >=
    GOAL_FLAT and every 10 N direction >= GOAL_PUSH)."""
    runs = arm_runs(results, reward, select, arm)
    return "\n".join(learner_table(seed_figures_by_algo(runs), ZMP_START_ALGOS)) + "\n"


def headline_markdown(
    results: str | os.PathLike[str],
    reward: str = "v3",
    select: str = "flat",
    arm: Arm = BASE,
) -> str:
    """<label>_headline.md (the README's): the benchmark's headline settings, the ZMP walker's
    success rates and each learner's mean over seeds."""
    runs = arm_runs(results, reward, select, arm)
    return "\n".join(headline_lines(results, runs)) + "\n"


def write_reports(results: str | os.PathLike[str]) -> list[Path]:
    """Write RESULTS/zmp_<reward>_runs.md (and zmp_<reward>_push_runs.md, and the other arms'
    reports) for every reward (and selection) with a landed ZMP-start run, each with
    its per-learner table as <label>_summary.md and its headline settings as
    <label>_headline.md."""
    written = []
    for reward in REWARDS:
        for arm in [BASE, *landed_arms(results, reward)]:
            for select in CRITERIA:
                name = label(reward, select, arm)
                if comparison_runs(Path(results), name):
                    path = Path(results) / report_name(name)
                    text = zmp_start_markdown(results, reward, select, arm)
                    write_text_atomic(path, text)
                    summary = Path(results) / f"{name}_summary.md"
                    write_text_atomic(summary, summary_markdown(results, reward, select, arm))
                    headline = Path(results) / f"{name}_headline.md"
                    text = headline_markdown(results, reward, select, arm)
                    write_text_atomic(headline, text)
                    written += [path, summary, headline]
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rewdecomp.studies.aida.zmp_start_report")
    parser.add_argument("results", nargs="?", default="docs/results/aida")
    args = parser.parse_args(argv)
    for path in write_reports(args.results):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The report of the runs started from the ZMP walker (beyond the paper): docs/results/aida/
zmp_<reward>_runs.md for each reward with a landed run (``examples/aida_comparison.py --start
zmp`` lands them and writes it), and zmp_<reward>_push_runs.md for the same runs' policies
chosen by the push selection (``--select push``, ``rewdecomp.studies.aida.push_selection``);
zmp_<reward>_b<β>_runs.md (and ``_push``) for HDPG trained with the weight sharpness β
(``--sharpness``).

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
from pathlib import Path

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


def label(reward: str, select: str = "flat", sharpness: float = 1.0) -> str:
    """The records' label (folders ``training/<label>_*``): ``"zmp_v3"`` for v3,
    ``"zmp_v3_push"`` for its push selection, ``"zmp_v3_b4"`` and ``"zmp_v3_b4_push"`` for the
    weight sharpness β = 4."""
    sharp = "" if sharpness == 1.0 else f"_b{sharpness:g}"
    return f"zmp_{reward}{sharp}" + ("_push" if select == "push" else "")


def dynamic_weights(algo: str) -> bool:
    """Whether ``algo``'s weights m_k adapt (its preset's ``weights`` is "dynamic"): the
    learners a weight sharpness applies to."""
    from rewdecomp.training.registry import algorithm_class

    return algorithm_class(algo).PRESET.get("weights") == "dynamic"


def sharpness_arms(results: str | os.PathLike[str], reward: str) -> list[float]:
    """The weight sharpnesses other than the paper's (1) with landed records on ``reward``."""
    pattern = re.compile(rf"zmp_{re.escape(reward)}_b([0-9.]+)(_push)?_[a-z0-9]+_s\d+")
    found = {
        float(m.group(1))
        for p in (Path(results) / "training").glob(f"zmp_{reward}_b*")
        if (m := pattern.fullmatch(p.name))
    }
    return sorted(found)


def arm_runs(
    results: str | os.PathLike[str], reward: str, select: str, sharpness: float
) -> list[Path]:
    """The runs of one report: the label's, and with another sharpness also the constant-weight
    learners' runs of the paper's form (what the sharpened HDPG is compared with)."""
    runs = comparison_runs(results, label(reward, select, sharpness))
    if sharpness != 1.0:
        for run in comparison_runs(results, label(reward, select)):
            if not dynamic_weights(json.loads((run / "config.json").read_text())["algo"]):
                runs.append(run)
    return runs


def _arg(name: str) -> str:
    return ZMP_START_ARGS[ZMP_START_ARGS.index(name) + 1]


def start_rows(select: str = "flat", sharpness: float = 1.0) -> list[tuple[str, str, str]]:
    """(setting, the comparison's, the ZMP start's) for every setting the start (and the push
    selection, with ``select`` "push", and another weight ``sharpness``) changes."""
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
    if sharpness != 1.0:
        rows.append(
            ("weight_sharpness", "1 (the paper's m_k)", f"{sharpness:g} (HDPG; MHDDPG has none)")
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


def selection_change_lines(
    results: str | os.PathLike[str], reward: str, sharpness: float = 1.0
) -> list[str]:
    """Per run with both selections' challenge trials: the step each selection chose and the
    benchmark's worst 10 N direction, flat and obstacle 0.6 cm rates of each pick."""
    mine, theirs = label(reward, "push", sharpness), label(reward, "flat", sharpness)
    flat = {p.name.removeprefix(theirs): p for p in comparison_runs(results, theirs)}
    push = comparison_runs(results, mine)
    lines = []
    for folder in push:
        other = flat.get(folder.name.removeprefix(mine))
        rows, others = read_challenge_summary(folder), other and read_challenge_summary(other)
        if rows is None or not others:
            continue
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


def zmp_start_markdown(
    results: str | os.PathLike[str],
    reward: str = "v3",
    select: str = "flat",
    sharpness: float = 1.0,
) -> str:
    """docs/results/aida/zmp_<reward>_runs.md (``select`` "push": zmp_<reward>_push_runs.md;
    another ``sharpness``: zmp_<reward>_b<sharpness>_runs.md, HDPG's runs with it beside the
    constant-weight learners' runs): the start's settings, the runs that have landed, the
    seeds' summary, the band the weights m_k moved in, when each component rose, the challenge
    tables and the between-learner tests; for the push selection also each run's picks under
    both selections."""
    name = label(reward, select, sharpness)
    criterion = " --criterion push" if select == "push" else ""
    arm = " --select push" if select == "push" else ""
    arm += f" --sharpness {sharpness:g}" if sharpness != 1.0 else ""
    shared = ""
    if sharpness != 1.0:
        shared = f", and the constant-weight learners' under `training/{label(reward, select)}_*`"
    lines = [
        "<!-- generated by python -m rewdecomp.studies.aida.zmp_start_report -->",
        "",
        f"Learners {', '.join(ZMP_START_ALGOS)} started from the ZMP walker (beyond the paper) on "
        f"`{variant_id(reward)}` and the benchmark robot (18 x 7 cm soles), pelvis CoM ±1.5 cm; "
        f"`python examples/aida_comparison.py --reward {reward} --start zmp"
        f"{arm}`. Otherwise the "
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
        *(f"| {key} | {theirs} | {ours} |" for key, theirs, ours in start_rows(select, sharpness)),
        "",
        f"Runs that have landed (records under `training/{name}_*`{shared}):",
        "",
    ]
    runs = arm_runs(results, reward, select, sharpness)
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
        *flat_failure_lines(runs, ZMP_START_ALGOS),
        "",
        "The benchmark's headline settings (the README's; 100 trials per setting, sideward: left "
        "and right pooled), the ZMP walker the learners started from beside each learner's "
        "success rates (mean ± sd over seeds):",
        "",
        *headline_lines(results, runs, spread=True),
        *(selection_change_lines(results, reward, sharpness) if select == "push" else []),
    ]
    return "\n".join([*lines, *body]) + "\n"


def summary_markdown(
    results: str | os.PathLike[str],
    reward: str = "v3",
    select: str = "flat",
    sharpness: float = 1.0,
) -> str:
    """<label>_summary.md: the report's per-learner challenge table alone (the README's): per
    learner over seeds, the mean ± sd of the success rates in the benchmark's trials (worst
    10 N: the lowest of the four directions) and the seeds that meet the goal (flat >=
    GOAL_FLAT and every 10 N direction >= GOAL_PUSH)."""
    runs = arm_runs(results, reward, select, sharpness)
    return "\n".join(learner_table(seed_figures_by_algo(runs), ZMP_START_ALGOS)) + "\n"


def headline_markdown(
    results: str | os.PathLike[str],
    reward: str = "v3",
    select: str = "flat",
    sharpness: float = 1.0,
) -> str:
    """<label>_headline.md (the README's): the benchmark's headline settings, the ZMP walker's
    success rates and each learner's mean over seeds."""
    runs = arm_runs(results, reward, select, sharpness)
    return "\n".join(headline_lines(results, runs)) + "\n"


def write_reports(results: str | os.PathLike[str]) -> list[Path]:
    """Write RESULTS/zmp_<reward>_runs.md (and zmp_<reward>_push_runs.md, and the arms of
    another sharpness) for every reward (and selection) with a landed ZMP-start run, each with
    its per-learner table as <label>_summary.md and its headline settings as
    <label>_headline.md."""
    written = []
    for reward in REWARDS:
        for sharpness in [1.0, *sharpness_arms(results, reward)]:
            for select in CRITERIA:
                name = label(reward, select, sharpness)
                if comparison_runs(Path(results), name):
                    path = Path(results) / report_name(name)
                    text = zmp_start_markdown(results, reward, select, sharpness)
                    write_text_atomic(path, text)
                    summary = Path(results) / f"{name}_summary.md"
                    write_text_atomic(summary, summary_markdown(results, reward, select, sharpness))
                    headline = Path(results) / f"{name}_headline.md"
                    text = headline_markdown(results, reward, select, sharpness)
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

"""The README's generated tables: the MuJoCo comparison at the committed budget and the
throughput against Stable-Baselines3, from the committed result files.

    python examples/readme_tables.py

Writes docs/results/mujoco_summary.md (from the committed ``runs.json``, each cell at its
largest budget) and docs/results/throughput.md (from the benchmarks' JSON), then refreshes the
``<!-- table: ... -->`` blocks of README.md and docs/throughput.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rewdecomp.studies.aida.challenges import refresh_tables
from rewdecomp.studies.mujoco_table.report import markdown_table
from rewdecomp.training.checkpoint import write_text_atomic

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
#: The methods of the paper's MuJoCo table.
PAPER_ALGOS = ("ddpg", "mhddpg", "hdpg", "ppo", "hdppo")
#: The paper's methods by the implementation they share; the summary shows a family at one budget.
FAMILIES = (("ddpg", "mhddpg", "hdpg"), ("ppo", "hdppo"))
#: Seeds each of a family's methods needs at a budget before the summary shows that budget.
MIN_SEEDS = 3

#: (row label, command, result file, our run, the run it is compared with, target).
THROUGHPUT_ROWS = (
    (
        "DDPG, 1 thread",
        "python benchmarks/offpolicy_throughput.py --threads 1 --steps 3000 --rounds 5",
        *("offpolicy_throughput_1thread", "ddpg", "sb3_ddpg", "1.5x"),
    ),
    ("HDPG vs our DDPG, same run", "", "offpolicy_throughput_1thread", "hdpg", "ddpg", "within 5%"),
    (
        "DDPG, 2 threads",
        "--threads 2 --rounds 3",
        "offpolicy_throughput_2threads",
        "ddpg",
        "sb3_ddpg",
        "1.5x",
    ),
    (
        "TD3, 1 thread",
        "python benchmarks/offpolicy_throughput.py --family td3 --threads 1 --steps 2000 "
        "--rounds 3",
        *("td3_throughput_1thread", "td3", "sb3_td3", "1.2x"),
    ),
    ("HDTD3 vs our TD3, same run", "", "td3_throughput_1thread", "hdtd3", "td3", "within 5%"),
    (
        "SAC, 1 thread",
        "--family sac --threads 1 --steps 2000 --rounds 3",
        *("sac_throughput_1thread", "sac", "sb3_sac", "1.2x"),
    ),
    ("HDSAC vs our SAC, same run", "", "sac_throughput_1thread", "hdsac", "sac", "within 5%"),
    (
        "PPO, 1 thread",
        "python benchmarks/onpolicy_throughput.py --threads 1 --steps 16384 --rounds 3",
        *("onpolicy_throughput_1thread", "ppo", "sb3_ppo", "1.3x"),
    ),
    (
        "HD-PPO, 1 thread, same run",
        "",
        *("onpolicy_throughput_1thread", "hdppo", "sb3_ppo", "1.3x"),
    ),
    ("HD-PPO vs our PPO, same run", "", "onpolicy_throughput_1thread", "hdppo", "ppo", "within 5%"),
)


def mujoco_summary(results: Path = RESULTS) -> str:
    """Best average test return, mean ± std over seeds, beside the paper's: for each family of
    the paper's methods (:data:`FAMILIES`) on each v5 env, the runs of the largest budget
    committed (``quick-*`` and ``paper-*`` folders) at which each of the family's methods has
    :data:`MIN_SEEDS` seeds (else the largest at which each has one), its seeds and steps in
    the cell: a family's rows are always runs of one budget, comparable with each other."""
    runs: list[dict] = []
    for folder in sorted(results.glob("quick-*")) + sorted(results.glob("paper-*")):
        runs += json.loads((folder / "runs.json").read_text())
    done = [r for r in runs if r.get("status") == "done" and r["algo"] in PAPER_ALGOS]
    seeds: dict[tuple[str, str, int], int] = {}
    for r in done:
        key = (r["algo"], r["env"], r["steps"])
        seeds[key] = seeds.get(key, 0) + 1
    chosen: dict[tuple[str, str], int] = {}
    for family in FAMILIES:
        for env in {r["env"] for r in done}:
            members = {a for a, e, _ in seeds if e == env and a in family}
            budgets = sorted({b for a, e, b in seeds if e == env and a in members}, reverse=True)
            for least in (MIN_SEEDS, 1):
                full = [
                    b for b in budgets if all(seeds.get((a, env, b), 0) >= least for a in members)
                ]
                if full:
                    chosen.update({(a, env): full[0] for a in members})
                    break
            else:
                chosen.update(
                    {(a, env): max(b for x, e, b in seeds if (x, e) == (a, env)) for a in members}
                )
    shown = [r for r in done if r["steps"] == chosen[(r["algo"], r["env"])]]
    note = (
        "Best average test return, mean ± std over seeds, for each family (DDPG, MHDDPG, HDPG; "
        f"PPO, HD-PPO) at the largest budget committed where each of its methods has {MIN_SEEDS} "
        "seeds (seeds and env steps in the cell); the paper's at 1M over 10 seeds."
    )
    return note + "\n\n" + markdown_table(shown, steps_in_cells=True) + "\n"


def _figure(x: float) -> str:
    return f"{x:.0f}" if x >= 1000 else f"{x:.1f}"


def throughput_table(results: Path = RESULTS) -> str:
    """Env steps per second on Hopper-v5, each pair of libraries side by side in one run."""
    lines = ["| benchmark (command) | ours | SB3 | ratio | target |", "|---|---|---|---|---|"]
    for label, command, name, ours, other, target in THROUGHPUT_ROWS:
        run = json.loads((results / f"{name}.json").read_text())
        median, ratio = run["median"], run["ratios"][f"{ours} / {other}"]
        head = f"{label} (`{command}`)" if command else label
        peer = _figure(median[other]) if other.startswith("sb3_") else ""
        shown = f"**{ratio:.2f}x**" if other.startswith("sb3_") else f"{ratio:.2f}x"
        lines.append(f"| {head} | {_figure(median[ours])} | {peer} | {shown} | {target} |")
    return "\n".join(lines) + "\n"


#: A change's cost (benchmarks/before_after.py): result files, the change, its two commits.
CHANGE = "the learners' heads and one train_update per gradient step"
LEARNER = "the off-policy learners as objects the loop calls"
BEFORE_AFTER = (
    *(
        (f"before_after_{family}{clock}", CHANGE, "d8660f1", "ab5bc7f..ea7cd21")
        for family in ("offpolicy", "onpolicy")
        for clock in ("", "_cpu")
    ),
    *(
        (f"before_after_learner_offpolicy{clock}", LEARNER, "ddec199", "1d713bc")
        for clock in ("", "_cpu")
    ),
)


def before_after_table(results: Path = RESULTS) -> str:
    """Each learner's env steps per second before and after a change, both trees side by side
    in one run (medians of alternating rounds), and the ratio after / before with its range
    over rounds."""
    lines = [
        "| change | learner | clock | rounds | before | after | after / before (per round) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, change, before, after in BEFORE_AFTER:
        if not (results / f"{name}.json").exists():
            continue
        run = json.loads((results / f"{name}.json").read_text())
        clock = "cpu" if "cpu clock" in run.get("label", "") else "wall"
        algos = [k.removesuffix("-after") for k in run["median"] if k.endswith("-after")]
        for algo in algos:
            b, a = run["runs"][f"{algo}-before"], run["runs"][f"{algo}-after"]
            per_round = [y / x for x, y in zip(b, a)]
            ratio = run["ratios"][f"{algo}-after / {algo}-before"]
            lines.append(
                f"| {change} ({before} → {after}) | {algo} | {clock} | {len(b)} | "
                f"{_figure(run['median'][f'{algo}-before'])} | "
                f"{_figure(run['median'][f'{algo}-after'])} | {ratio:.2f}x "
                f"({min(per_round):.2f}-{max(per_round):.2f}) |"
            )
    return "\n".join(lines) + "\n"


def main() -> int:
    write_text_atomic(RESULTS / "mujoco_summary.md", mujoco_summary())
    write_text_atomic(RESULTS / "throughput.md", throughput_table())
    write_text_atomic(RESULTS / "before_after.md", before_after_table())
    for doc in (ROOT / "README.md", ROOT / "docs" / "throughput.md"):
        refresh_tables(doc)
    print(
        "docs/results/mujoco_summary.md, throughput.md, before_after.md; README.md and "
        "docs/throughput.md refreshed"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A table of AIDA training runs from their committed files (config.json, metrics.json, walk.json).

print(training_markdown(["docs/results/aida/training/v1_hdpg_paper", ...]))
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rewdecomp.envs.aida import sole_scales
from rewdecomp.envs.aida_model import BENCHMARK_SOLE_SCALE, sole_size_cm
from rewdecomp.studies.aida.seed_challenges import REWARDS, comparison_runs, variant_id
from rewdecomp.studies.aida.selection import CRITERION
from rewdecomp.studies.aida.stats import comparable_pairs, difference_cells, mean_sd
from rewdecomp.training.loading import saved_config_dict

#: settings shown beside each run
SHOWN = (
    "actor_lr",
    "critic_lr",
    "auto_alpha",
    "noise",
    "noise_sigma",
    "target_clip",
    "lr",
    "gamma",
    "gae_lambda",
    "num_envs",
    "log_std_init",
)


def trained_env_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """The env settings a run's ``config.json`` trained with, defaults that changed since
    included (:data:`rewdecomp.training.loading.CHANGED_ENV_DEFAULTS`)."""
    state = {key: config[key] for key in ("config", "versions") if key in config}
    return saved_config_dict({**state, "env_id": config["env"]}).get("env_kwargs") or {}


def run_row(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """One run's figures: algorithm, env, seed, steps, episodes, best and final test return, the
    final test episodes' components, and the 10 s walks (falls, distance)."""
    folder = Path(folder)
    config = json.loads((folder / "config.json").read_text())
    metrics = json.loads((folder / "metrics.json").read_text())
    walk = json.loads((folder / "walk.json").read_text())
    return {
        "run": folder.name,
        "algo": config["algo"],
        "env": config["env"],
        "seed": config["seed"],
        "settings": {k: config["config"][k] for k in SHOWN if k in config["config"]},
        "sole_scale": trained_env_kwargs(config).get("sole_scale", BENCHMARK_SOLE_SCALE),
        "continued_from": config.get("continued_from"),
        "steps": metrics["num_steps"],
        "episodes": metrics["num_episodes"],
        "best_return": metrics["best_return"],
        "final_return": metrics["final_return"],
        "walks": walk["episodes"],
        "falls": walk["falls"],
        "distance_mean": walk["distance_mean_m"],
        "distance_max": walk["distance_max_m"],
    }


def settings_text(settings: dict[str, Any]) -> str:
    """The learning settings that tell runs apart: actor and critic lr and the temperature for
    the SAC family, actor and critic lr, exploration noise and ``target_clip`` for the other
    replay learners, and lr,
    gamma, lambda, envs and the policy's initial sigma (exp of ``log_std_init``, in action
    units) for the PPO family."""
    if "auto_alpha" in settings:
        alpha = "automatic α" if settings["auto_alpha"] else "fixed α"
        return f"actor lr {settings['actor_lr']:g}, critic lr {settings['critic_lr']:g}, {alpha}"
    if "actor_lr" in settings:
        critic = f", critic lr {settings['critic_lr']:g}" if "critic_lr" in settings else ""
        clip = ", targets clamped to the return ranges" if settings.get("target_clip") else ""
        return (
            f"actor lr {settings['actor_lr']:g}{critic}, {settings.get('noise', '?')} σ "
            f"{settings.get('noise_sigma', '?')}{clip}"
        )
    return (
        f"lr {settings['lr']:g}, γ {settings['gamma']}, λ {settings['gae_lambda']}, "
        f"{settings['num_envs']} envs, initial σ {math.exp(settings['log_std_init']):.2f}"
    )


def run_settings(row: dict[str, Any]) -> str:
    """:func:`settings_text` of a :func:`run_row`, the robot's soles, and for a run continued
    from another's checkpoint (``train_aida.py --continue-from``) where it started."""
    text = settings_text(row["settings"])
    length, width = sole_size_cm(sole_scales(row.get("sole_scale", BENCHMARK_SOLE_SCALE)))
    text += f", {length:g} x {width:g} cm soles"
    source = row.get("continued_from")
    if source:
        text += (
            f"; continued from step {source['step']:,} of {Path(source['checkpoint']).parent.name}"
        )
    return text


def training_markdown(folders: Sequence[str | os.PathLike[str]]) -> str:
    """One line per run folder."""
    lines = [
        "| run | algo | env | seed | settings | steps | episodes | best / final test return "
        "| 10 s walks: falls, mean (max) distance |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for f in folders:
        r = run_row(f)
        lines.append(
            f"| {r['run']} | {r['algo']} | {r['env'].split('/')[-1]} | {r['seed']} | "
            f"{run_settings(r)} | "
            f"{r['steps']:,} | {r['episodes']:,} | {r['best_return']:.1f} / "
            f"{r['final_return']:.1f} | {r['falls']} of {r['walks']}, {r['distance_mean']:.2f} "
            f"({r['distance_max']:.2f}) m |"
        )
    return "\n".join(lines) + "\n"


def _continued(folder: Path) -> bool:
    """Whether the run in ``folder`` went on from another's checkpoint (its components rose in
    the source run, so its rise.json says nothing of when)."""
    config = folder / "config.json"
    return config.is_file() and bool(json.loads(config.read_text()).get("continued_from"))


def rise_table(folders: Sequence[str | os.PathLike[str]]) -> str:
    """When each component rose, for the runs among ``folders`` that have a ``rise.json``
    (written by examples/train_aida.py; rewdecomp.training.curves.component_rise), except
    runs continued from another's checkpoint."""
    from rewdecomp.training.curves import rise_markdown

    rises = {
        Path(f).name: json.loads((Path(f) / "rise.json").read_text())
        for f in folders
        if (Path(f) / "rise.json").is_file() and not _continued(Path(f))
    }
    return rise_markdown(rises) if rises else "(no run has a rise.json yet)\n"


def _run_files(folders: Sequence[str | os.PathLike[str]], name: str) -> dict[str, Any]:
    """Run folder name -> its JSON file ``name``, for the runs among ``folders`` that have one."""
    return {
        Path(f).name: json.loads((Path(f) / name).read_text())
        for f in folders
        if (Path(f) / name).is_file()
    }


def critic_table(folders: Sequence[str | os.PathLike[str]]) -> str:
    """What the Q heads learned, for the runs among ``folders`` that have a ``critic.json``
    (rewdecomp.training.curves.critic_summary): per head its mean Q at the end of training, the
    range of returns its rewards allow, and the share of its logged values outside that range."""
    runs = _run_files(folders, "critic.json")
    if not runs:
        return "(no run has a critic.json yet)\n"
    heads = list(dict.fromkeys(h for critic in runs.values() for h in critic))
    lines = [
        "| run | " + " | ".join(heads) + " |",
        "|---|" + "---|" * len(heads),
    ]
    for name, critic in runs.items():
        cells = []
        for h in heads:
            if h not in critic:
                cells.append("")
                continue
            c = critic[h]
            low, high = (
                ("-∞", "∞")[i] if b is None else f"{b:g}" for i, b in enumerate(c["bounds"])
            )
            cells.append(f"{c['final']:+.1f}; range [{low}, {high}]; {c['outside']:.0%} outside")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def budget(steps: int) -> int:
    """A run's step budget: its steps to the nearest 5,000 (runs stop at the first episode
    end after their budget, so 300,861 steps is the 300k budget)."""
    return 5_000 * round(steps / 5_000)


def algorithm_table(folders: Sequence[str | os.PathLike[str]]) -> str:
    """The runs grouped by algorithm, settings and step budget, one line per group: its seeds,
    the mean ± sample sd over seeds of the best test return and of the 10 s walks' mean
    distance, and all its walks' falls (the paper's comparison at equal budgets, over seeds)."""
    groups: dict[tuple[str, str, str, int], list[dict[str, Any]]] = {}
    for f in folders:
        r = run_row(f)
        key = (r["algo"], r["env"].split("/")[-1], run_settings(r), budget(r["steps"]))
        groups.setdefault(key, []).append(r)
    lines = [
        "| algo | env | settings | budget | seeds | best test return | walks: falls "
        "| walks: mean distance (m) | runs |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (algo, env, settings, steps), rows in sorted(
        groups.items(), key=lambda item: (item[0][1], item[0][2], item[0][3], item[0][0])
    ):
        rows.sort(key=lambda r: r["seed"])
        seeds = ", ".join(str(r["seed"]) for r in rows)
        falls = sum(r["falls"] for r in rows)
        walks = sum(r["walks"] for r in rows)
        lines.append(
            f"| {algo} | {env} | {settings} | {steps:,} | {seeds} | "
            f"{mean_sd([r['best_return'] for r in rows], 1)} | {falls} of {walks} | "
            f"{mean_sd([r['distance_mean'] for r in rows], 2)} | "
            f"{', '.join(r['run'] for r in rows)} |"
        )
    return "\n".join(lines) + "\n"


def selection_table(folders: Sequence[str | os.PathLike[str]]) -> str:
    """The kept policies of the runs among ``folders`` that have a ``selection.json``
    (rewdecomp.studies.aida.selection): per run, each kept policy's success rate on the selection's
    flat-ground trials (after a slash, its rate in the second round, if it had one), the
    selected one in bold."""
    runs = _run_files(folders, "selection.json")
    if not runs:
        return "(no run has a selection.json yet)\n"
    lines = [
        "| run | trials per policy (seeds) | success rate of each kept policy (env step: rate) "
        "| selected |",
        "|---|---|---|---|",
    ]
    for name, sel in runs.items():
        chosen = sel["selected"]["step"]
        cells = []
        for p in sel["policies"]:
            cell = f"{p['step'] / 1000:g}k: {p['success_rate']:.2f}"
            if "confirm_success_rate" in p:
                cell += f" / {p['confirm_success_rate']:.2f}"
            cells.append(f"**{cell}**" if p["step"] == chosen else cell)
        seeds = _seed_range(sel["trials"], sel["first_seed"])
        best = sel["selected"]
        rate, distance = best["success_rate"], best["distance_mean"]
        if "confirm" in sel:
            c = sel["confirm"]
            seeds += f"; the best {c['candidates']}: {_seed_range(c['trials'], c['first_seed'])}"
            rate, distance = best["confirm_success_rate"], best["confirm_distance_mean"]
        if sel.get("criterion") != CRITERION:
            seeds += "; scored by forward distance without a fall, not straight walking"
        lines.append(
            f"| {name} | {seeds} | {', '.join(cells)} | {chosen / 1000:g}k "
            f"({rate:.2f}, {distance:.2f} m) |"
        )
    return "\n".join(lines) + "\n"


def _seed_range(trials: int, first: int) -> str:
    return f"{trials} ({first}-{first + trials - 1})"


def v1_runs(results: str | os.PathLike[str]) -> list[Path]:
    """The committed runs on the walking variant: ``results/training/v1_*``, sorted."""
    return sorted(p for p in (Path(results) / "training").glob("v1_*") if p.is_dir())


def comparison_figure(
    folders: Sequence[str | os.PathLike[str]],
    path: str | os.PathLike[str],
    labels: Sequence[str] | None = None,
    x: str = "episode",
) -> Path:
    """The paper's component-reward figure for several committed runs, from each folder's
    ``curves.json`` (written by examples/train_aida.py); lines labelled by ``labels`` or by the
    runs' algorithm and seed."""
    from rewdecomp.training.curves import plot_component_comparison

    if labels is not None and len(labels) != len(folders):
        raise ValueError(f"{len(labels)} labels for {len(folders)} runs")
    curves = {}
    for i, folder in enumerate(folders):
        file = Path(folder) / "curves.json"
        if not file.is_file():
            raise FileNotFoundError(
                f"{file} is missing: rerun examples/train_aida.py on the run with --steps equal "
                "to its steps to write it"
            )
        if labels is None:
            config = json.loads((Path(folder) / "config.json").read_text())
            label = f"{config['algo'].upper()} seed {config['seed']}"
        else:
            label = labels[i]
        curves[label] = json.loads(file.read_text())
    return plot_component_comparison(curves, path, x=x)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rewdecomp.studies.aida.training_report [RESULTS]``: write RESULTS/training_v1.md,
    RESULTS/rise_v1.md, RESULTS/algorithms_v1.md, RESULTS/critic_v1.md, RESULTS/selection_v1.md
    and RESULTS/v2_runs.md with its figure RESULTS/v2_curves.png (default docs/results/aida),
    v3_runs.md and v3_curves.png once v3 runs have landed, and refresh the tables of
    RESULTS/README.md. ``--compare RUN ... --figure PNG``: instead, overlay those runs'
    per-component curves in one figure."""
    import argparse

    from rewdecomp.studies.aida.challenges import refresh_tables
    from rewdecomp.training.checkpoint import write_text_atomic

    parser = argparse.ArgumentParser(prog="python -m rewdecomp.studies.aida.training_report")
    parser.add_argument("results", nargs="?", default="docs/results/aida")
    parser.add_argument("--compare", nargs="+", metavar="RUN", help="run folders to overlay")
    parser.add_argument("--labels", nargs="+", help="one per --compare run")
    parser.add_argument("--figure", help="the PNG --compare writes")
    parser.add_argument("--x", choices=("episode", "step"), default="episode")
    args = parser.parse_args(argv)
    if args.compare:
        if not args.figure:
            parser.error("--compare needs --figure PATH")
        try:
            comparison_figure(args.compare, args.figure, args.labels, args.x)
        except (FileNotFoundError, ValueError) as e:
            parser.error(str(e))
        return 0
    results = Path(args.results)
    write_text_atomic(results / "training_v1.md", training_markdown(v1_runs(results)))
    write_text_atomic(results / "rise_v1.md", rise_table(v1_runs(results)))
    write_text_atomic(results / "algorithms_v1.md", algorithm_table(v1_runs(results)))
    write_text_atomic(results / "critic_v1.md", critic_table(v1_runs(results)))
    write_text_atomic(results / "selection_v1.md", selection_table(v1_runs(results)))
    for reward in REWARDS:
        if reward == "v2" or comparison_runs(results, reward):
            write_text_atomic(results / report_name(reward), runs_markdown(results, reward))
            write_comparison_figure(results, reward)
    if (results / "README.md").exists():
        refresh_tables(results / "README.md")
    return 0


#: The comparison over seeds on the straight-walking variant: its learners, seeds, budget and
#: the settings every run shares beyond the preset (train_aida.py's defaults otherwise).
V2_ALGOS = ("ddpg", "mhddpg", "hdpg", "hdsac")
V2_SEEDS = (0, 1, 2, 3, 4)


def report_name(reward: str = "v2") -> str:
    """The report of the runs on ``rewdecomp/AidaWalk-<reward>``: ``"v2_runs.md"`` for v2
    (``reward`` may be a runs' label: ``"zmp_v3_runs.md"``, zmp_start_report's)."""
    return f"{reward}_runs.md"


def figure_name(reward: str = "v2") -> str:
    """The figure beside that report: ``"v2_curves.png"`` for v2."""
    return f"{reward}_curves.png"


V2_FIGURE = figure_name("v2")
V2_BUDGET = 800_000
#: every this many steps a run evaluates, keeps its policy and checkpoints
V2_EVERY = 25_000
#: the action range: the stand pose ± this (rad)
V2_ACTION_SCALE = 0.7
#: the selection: flat trials per kept policy, the best this many again on more trials
V2_SELECT_TRIALS = 50
V2_CONFIRM = 3
V2_CONFIRM_TRIALS = 200
#: the selected policy's trials per challenge setting
V2_BENCH_TRIALS = 100
V2_SETS = (
    "actor_lr=3e-4",
    "critic_lr=3e-4",
    "noise=gaussian",
    "noise_sigma=0.05",
    "target_clip=true",
    "keep_policies=true",
)
#: The ZMP-start arm (beyond the paper, ``aida_comparison.py --start zmp``): the learner starts from
#: 50,000 steps of the closed-loop ZMP walker (behaviour cloning, critic pretraining, the
#: demonstrations in the replay buffer and, with ``bc_weight``, in the actor loss), with actions of
#: the stand pose ± 1.3 rad, which hold the walker's gait (docs/results/aida/action_range.md), and
#: a smaller budget, since it starts from a walk.
ZMP_START_BUDGET = 300_000
ZMP_START_ACTION_SCALE = 1.3
ZMP_START_ARGS = (
    "--demos", "50000", "--demo-walker", "zmp", "--demo-noise", "0.01", "--bc-epochs", "30",
    "--critic-pretrain", "20000", "--start-steps", "0",
)  # fmt: skip
ZMP_START_SETS = ("bc_weight=10.0",)
#: The learners that can start from demonstrations (a deterministic actor: the DDPG family).
ZMP_START_ALGOS = ("ddpg", "mhddpg", "hdpg")
#: Settings of V2_SETS the SAC family does not take (its own exploration and rates).
SAC_FREE = ("noise", "noise_sigma", "target_clip", "actor_lr", "critic_lr")
#: The settings compared with the paper's (its AIDA preset on the paper's reward).
PAPER_KEYS = (
    "actor_lr",
    "critic_lr",
    "noise",
    "noise_sigma",
    "target_clip",
    "reward_scale",
    "obs_norm",
    "batch_size",
    "gamma",
    "weight_period",
    "weight_sharpness",
    "frame_stack",
)


def paper_deviations(algo: str, config: dict[str, Any], env_id: str) -> list[tuple[str, str, str]]:
    """(setting, the paper's, this run's) for every setting of :data:`PAPER_KEYS`, the env and
    its action scale where a run's ``config`` (a config dict) differs from the paper's AIDA
    preset for ``algo`` (``aida`` on ``rewdecomp/AidaWalk-v0``, whole-range actions)."""
    from rewdecomp.training.registry import algorithm_class

    paper = algorithm_class(algo).Config.preset("aida").to_dict()
    rows = [
        (key, str(paper[key]), str(config[key]))
        for key in PAPER_KEYS
        if key in config and key in paper and config[key] != paper[key]
    ]
    if env_id != "rewdecomp/AidaWalk-v0":
        rows.append(("env (the reward)", "rewdecomp/AidaWalk-v0", env_id))
    scale = (config.get("env_kwargs") or {}).get("action_scale")
    if scale is not None:
        rows.append(("action_scale", "the whole joint range", f"stand pose ± {scale:g} rad"))
    return rows


def v2_sets(algo: str) -> list[str]:
    """The ``--set`` settings of :data:`V2_SETS` a learner of the comparison trains with (the
    SAC family leaves out :data:`SAC_FREE`)."""
    return [s for s in V2_SETS if not (algo.endswith("sac") and s.split("=")[0] in SAC_FREE)]


def v2_protocol_config(algo: str) -> dict[str, Any]:
    """The config a run of the comparison trains with (train_aida.py's env settings)."""
    from rewdecomp.training.registry import algorithm_class

    env_kwargs = {
        "com_offset": 0.015,
        "duration": 10.0,
        "action_scale": V2_ACTION_SCALE,
        "sole_scale": list(BENCHMARK_SOLE_SCALE),
    }
    cls = algorithm_class(algo)
    config = cls.Config.preset("aida-walk", env_kwargs=env_kwargs).with_overrides(v2_sets(algo))
    return config.to_dict()


def runs_markdown(results: str | os.PathLike[str], reward: str = "v2") -> str:
    """docs/results/aida/v2_runs.md (``reward``: v3_runs.md, the same protocol on AidaWalk-v3):
    the comparison's protocol, each learner's settings that differ from the paper's, and the
    runs that have landed (steps, the band m_k moved in, the selection's pick, the challenges,
    what each variant's reward pays them)."""
    from rewdecomp.studies.aida.reward_returns import returns_file, returns_lines

    env_id = variant_id(reward)
    lines = [
        "<!-- generated by python -m rewdecomp.studies.aida.training_report -->",
        "",
        f"The protocol: learners {', '.join(V2_ALGOS)}; seeds {', '.join(map(str, V2_SEEDS))}; "
        f"{V2_BUDGET:,} env steps each on `{env_id}` and the benchmark robot "
        f"(18 x 7 cm soles), pelvis CoM ±1.5 cm; every evaluation's policy kept (every "
        f"{V2_EVERY:,} steps) and one chosen by `examples/select_policy.py RUN --trials "
        f"{V2_SELECT_TRIALS} --confirm {V2_CONFIRM} --confirm-trials {V2_CONFIRM_TRIALS}` "
        "(flat-ground trials, seeds 1000-1249, apart from the benchmark's 0-999), then "
        f"benchmarked with {V2_BENCH_TRIALS} trials per setting.",
        "",
        "Settings that differ from the paper's:",
        "",
        "| learner | setting | the paper's | the comparison's |",
        "|---|---|---|---|",
    ]
    for algo in V2_ALGOS:
        for key, paper, mine in paper_deviations(algo, v2_protocol_config(algo), env_id):
            lines.append(f"| {algo} | {key} | {paper} | {mine} |")
    lines += ["", f"Runs that have landed (records under `training/{reward}_*`):", ""]
    runs = comparison_runs(results, reward)
    if not runs:
        return "\n".join([*lines, "(none yet)"]) + "\n"
    lines += landed_table(runs)
    algos = {
        folder.name: json.loads((folder / "config.json").read_text())["algo"] for folder in runs
    }
    from rewdecomp.studies.aida.seed_challenges import challenge_lines, flat_failure_lines

    # the learners' own reward first, then the other variant's on the same trials
    readings = sorted(REWARDS, key=lambda r: r != reward)
    tail = [
        *challenge_lines(runs, V2_ALGOS, V2_PAIRS),
        *flat_failure_lines(runs, V2_ALGOS),
        *[
            line
            for r in readings
            for line in returns_lines(
                Path(results) / returns_file(variant_id(r)), algos, V2_ALGOS, env_id
            )
        ],
    ]
    figure = [
        "",
        f"![test return against steps per seed and learner; each seed's selected policy on flat "
        f"ground]({figure_name(reward)})",
    ]
    body = [*v2_seed_summary(runs), *figure, *v2_weight_lines(runs), *v2_rise_lines(runs), *tail]
    return "\n".join([*lines, *body]) + "\n"


def landed_table(runs: Sequence[Path]) -> list[str]:
    """One row per landed run: its learner, seed, steps, episodes, the band its weights m_k
    moved in and the policy the selection chose."""
    lines = [
        "| run | algo | seed | steps | episodes | m_k band after the first update | selected |",
        "|---|---|---|---|---|---|---|",
    ]
    for folder in runs:
        config = json.loads((folder / "config.json").read_text())
        metrics = json.loads((folder / "metrics.json").read_text())
        band = "-"
        if (folder / "weights.json").exists():
            weights = json.loads((folder / "weights.json").read_text())
            low = min(w["min"] for w in weights.values())
            high = max(w["max"] for w in weights.values())
            band = f"{low:.2f}-{high:.2f}"
        chosen = "-"
        if (folder / "selection.json").exists():
            best = json.loads((folder / "selection.json").read_text())["selected"]
            rate = best.get("confirm_success_rate", best["success_rate"])
            chosen = f"{best['step'] / 1000:g}k ({rate:.2f} of its selection trials)"
        lines.append(
            f"| {folder.name} | {config['algo']} | {config['seed']} | {metrics['num_steps']:,} | "
            f"{metrics['num_episodes']:,} | {band} | {chosen} |"
        )
    return lines


def v2_weight_lines(runs: Sequence[Path]) -> list[str]:
    """Per learner whose weights move and per component, the band m_k moved in over its seeds
    (the smallest and largest m_k after the first recomputation) and its final m_k (mean ± sd
    over seeds), from each run's ``weights.json``; the paper's bound beside it is in
    docs/equations.md."""
    by_algo: dict[str, list[dict[str, dict[str, float]]]] = {}
    for folder in runs:
        if (folder / "weights.json").is_file():
            algo = json.loads((folder / "config.json").read_text())["algo"]
            by_algo.setdefault(algo, []).append(json.loads((folder / "weights.json").read_text()))
    moving = {
        algo: seeds
        for algo, seeds in by_algo.items()
        if any(w["min"] != w["max"] for per in seeds for w in per.values())
    }
    if not moving:
        return []
    from rewdecomp.weights import weight_bounds

    names = list(next(iter(moving.values()))[0])
    low_bound, high_bound = weight_bounds(len(names))
    lines = [
        "",
        "The dynamic weights m_k per component over seeds (band: the smallest and largest m_k "
        "after the first recomputation in any seed; final: mean ± sd over seeds; the paper's "
        f"form bounds m_k to [{low_bound:.2f}, {high_bound:.2f}] for {len(names)} components, "
        "`rewdecomp.weights.weight_bounds`, docs/equations.md):",
        "",
        "| learner | seeds | component | band | final |",
        "|---|---|---|---|---|",
    ]
    for algo in [a for a in V2_ALGOS if a in moving]:
        seeds = moving[algo]
        for name in seeds[0]:
            low = min(per[name]["min"] for per in seeds)
            high = max(per[name]["max"] for per in seeds)
            final = mean_sd([per[name]["final"] for per in seeds], 2)
            lines.append(f"| {algo} | {len(seeds)} | {name} | {low:.2f}-{high:.2f} | {final} |")
    return lines


def v2_rise_lines(runs: Sequence[Path]) -> list[str]:
    """When each component's training return rose in each run (:func:`rise_table`), and per
    learner the seeds in which balance (the ``fall`` component) rose before the gait did."""
    with_rise = [r for r in runs if (r / "rise.json").is_file()]
    if not with_rise:
        return []
    lines = [
        "",
        "When each component's training return rose (the first episode at which its "
        "100-episode moving average covered half the way from its start to its best; "
        "`rewdecomp.training.curves.component_rise`):",
        "",
        rise_table(with_rise).rstrip("\n"),
        "",
        "Balance before gait (seeds in which `fall` rose at an earlier episode than `gait`):",
        "",
    ]
    by_algo: dict[str, list[bool]] = {}
    for folder in with_rise:
        rise = json.loads((folder / "rise.json").read_text())
        fall, gait = rise["fall"]["episode"], rise["gait"]["episode"]
        first = fall is not None and (gait is None or fall < gait)
        algo = json.loads((folder / "config.json").read_text())["algo"]
        by_algo.setdefault(algo, []).append(first)
    for algo in [a for a in V2_ALGOS if a in by_algo]:
        flags = by_algo[algo]
        lines.append(f"- {algo}: {sum(flags)} of {len(flags)}")
    return lines


#: Evaluations averaged into a run's late return: the last 100,000 steps at 25,000 apart.
LATE_EVALUATIONS = 4
#: The pairs of learners compared over seeds: the weights' question first.
V2_PAIRS = (("mhddpg", "hdpg"), ("ddpg", "mhddpg"), ("ddpg", "hdpg"), ("hdpg", "hdsac"))


def write_comparison_figure(results: str | os.PathLike[str], reward: str = "v2") -> Path | None:
    """RESULTS/v2_curves.png (``reward``: its ``figure_name``;
    :func:`rewdecomp.studies.aida.v2_figure.plot_v2_comparison`) from the landed runs on that
    variant; None, and nothing written, before any has evaluations."""
    from rewdecomp.studies.aida.v2_figure import plot_v2_comparison, v2_curves

    runs = comparison_runs(results, reward)
    curves = v2_curves(runs, V2_ALGOS)
    if not curves:
        return None
    path = Path(results) / figure_name(reward)
    return plot_v2_comparison(curves, v2_distances(runs), path, f"AIDA {reward}")


def v2_distances(runs: Sequence[Path]) -> dict[str, dict[int, float]]:
    """``algo -> seed -> distance (m)`` of each run's selected policy, the figure of
    :func:`v2_seed_figures` the summary table averages; runs before their selection left out."""
    out: dict[str, dict[int, float]] = {}
    for figures in filter(None, map(v2_seed_figures, runs)):
        out.setdefault(figures["algo"], {})[figures["seed"]] = figures["distance"]
    return out


def v2_seed_figures(folder: Path) -> dict[str, Any] | None:
    """One landed run's figures for the comparison over seeds, or None before its selection:
    ``late_return`` (the mean test return of its last :data:`LATE_EVALUATIONS` evaluations),
    ``best_straight`` (the largest share of straight walks any kept policy made in the
    selection's trials) and ``distance`` (the selected policy's mean distance in its
    confirmation trials, m)."""
    metrics = json.loads((folder / "metrics.json").read_text())
    evaluations = metrics.get("evaluations") or []
    if not evaluations or not (folder / "selection.json").exists():
        return None
    selection = json.loads((folder / "selection.json").read_text())
    chosen = selection["selected"]
    late = [e["mean"] for e in evaluations[-LATE_EVALUATIONS:]]
    config = json.loads((folder / "config.json").read_text())
    return {
        "algo": config["algo"],
        "seed": int(config["seed"]),
        "late_return": sum(late) / len(late),
        "best_straight": max(p["success_rate"] for p in selection["policies"]),
        "distance": chosen.get("confirm_distance_mean", chosen["distance_mean"]),
    }


def v2_seed_summary(runs: Sequence[Path]) -> list[str]:
    """The comparison's lines over seeds: per learner the late return, the seeds with a policy
    that walks straight in >= 90% of its selection trials, the selected policies' distance
    (mean ± sd over seeds); and for each pair of :data:`V2_PAIRS` with two seeds or more on
    both sides, the difference of means and the two-sided permutation p over seeds."""
    by_algo: dict[str, list[dict[str, Any]]] = {}
    for folder in runs:
        figures = v2_seed_figures(folder)
        if figures is not None:
            by_algo.setdefault(figures["algo"], []).append(figures)
    if not by_algo:
        return []
    lines = [
        "",
        f"Per learner over seeds (mean ± sd; late return: the mean test return of the last "
        f"{LATE_EVALUATIONS} evaluations; straight: seeds with a kept policy that walks straight "
        "in >= 90% of its 50 selection trials; distance: the selected policy's mean distance in "
        "its 200 confirmation trials):",
        "",
        "| learner | seeds | late return | straight | distance (m) |",
        "|---|---|---|---|---|",
    ]
    for algo in [a for a in V2_ALGOS if a in by_algo]:
        seeds = by_algo[algo]
        straight = sum(s["best_straight"] >= 0.9 for s in seeds)
        lines.append(
            f"| {algo} | {len(seeds)} | {mean_sd([s['late_return'] for s in seeds], 1)} | "
            f"{straight} of {len(seeds)} | {mean_sd([s['distance'] for s in seeds], 2)} |"
        )
    pairs = comparable_pairs(V2_PAIRS, by_algo)
    if not pairs:
        return [*lines, "", "Between learners: not yet two seeds on both sides of any pair."]
    lines += [
        "",
        "Between learners over seeds (B − A with its 95% percentile-bootstrap interval over "
        "seeds; two-sided permutation p, with the smallest p the seed counts allow):",
        "",
        "| A | B | late return: B − A | interval | p (smallest) | distance: B − A (m) "
        "| interval | p (smallest) | seeds |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for a, b in pairs:
        cells = []
        for key, digits in (("late_return", 1), ("distance", 2)):
            xa = [s[key] for s in by_algo[a]]
            xb = [s[key] for s in by_algo[b]]
            cells += difference_cells(xa, xb, digits, interval=True)
        lines.append(f"| {a} | {b} | {' | '.join(cells)} | {len(by_algo[a])} / {len(by_algo[b])} |")
    return lines


if __name__ == "__main__":
    raise SystemExit(main())

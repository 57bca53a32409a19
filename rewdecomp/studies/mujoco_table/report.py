"""Tables, robust statistics and plots from the runs of a grid."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.studies.iqm import iqm_ci
from rewdecomp.studies.mujoco_table.across_envs import report_sections
from rewdecomp.studies.mujoco_table.grid import RESULT_NAME
from rewdecomp.studies.mujoco_table.published import METRICS, PAPER, PUBLISHED
from rewdecomp.studies.power import (
    detectable_difference,
    pooled_sd,
    seeds_cell,
    smallest_p,
    split_matrix,
)
from rewdecomp.training.registry import ALGORITHMS, algorithm_names
from rewdecomp.training.registry import label as algo_label


def load_results(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Every run's ``result.json`` under ``out/runs``."""
    return [json.loads(p.read_text()) for p in sorted(Path(out).glob(f"runs/*/*/*/{RESULT_NAME}"))]


def _family(env: str) -> str:
    return env.split("-")[0]


def _group(results: list[dict[str, Any]], metric: str) -> dict[tuple[str, str], np.ndarray]:
    groups: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in results:
        if r.get("status") == "done" and r.get(metric) is not None:
            groups[(r["algo"], r["env"])].append(float(r[metric]))
    return {k: np.array(v) for k, v in groups.items()}


def _order(results: list[dict[str, Any]]) -> tuple[list[str], list[str]]:
    seen = dict.fromkeys(r["algo"] for r in results)
    registered = algorithm_names()
    algos = [a for a in registered if a in seen] + [a for a in seen if a not in registered]
    families = ["Hopper", "Walker2d", "HalfCheetah"]
    envs = sorted(
        dict.fromkeys(r["env"] for r in results),
        key=lambda e: (families.index(_family(e)) if _family(e) in families else 9, e),
    )
    return algos, envs


def steps_label(steps: int) -> str:
    """A run's env steps in short: 60000 -> "60k", 1000000 -> "1M"."""
    if steps >= 1_000_000 and steps % 100_000 == 0:
        return f"{steps / 1_000_000:g}M"
    return f"{steps / 1000:g}k" if steps % 1000 == 0 else f"{steps:,}"


def markdown_table(
    results: list[dict[str, Any]], metric: str = "best_return", steps_in_cells: bool = False
) -> str:
    """The paper's layout: one row per algorithm, one column per env; ours mean +- std (n seeds,
    and with ``steps_in_cells`` the runs' env steps) and the paper's figure beside it."""
    algos, envs = _order(results)
    groups = _group(results, metric)
    budgets: dict[tuple[str, str], set[int]] = defaultdict(set)
    for r in results:
        if steps_in_cells and r.get("status") == "done":
            budgets[(r["algo"], r["env"])].add(int(r["steps"]))
    head = "| method | " + " | ".join(f"{e} (ours) | {_family(e)} (paper, v3)" for e in envs) + " |"
    rows = [head, "|---|" + "---|---|" * len(envs)]
    for algo in algos:
        cells = []
        for env in envs:
            x = groups.get((algo, env))
            n = f"n={len(x)}" if x is not None else ""
            if x is not None and steps_in_cells:
                n += ", " + " / ".join(steps_label(b) for b in sorted(budgets[(algo, env)]))
            ours = f"{x.mean():.1f} ± {x.std():.1f} ({n})" if x is not None else "—"
            cells += [ours, _reference(algo, env, "{:.1f} ± {:.1f}", " (tianshou)", "—")]
        rows.append(f"| {algo_label(algo)} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def latex_table(results: list[dict[str, Any]], metric: str = "best_return") -> str:
    algos, envs = _order(results)
    groups = _group(results, metric)
    cols = "l" + "rr" * len(envs)
    lines = [
        f"\\begin{{tabular}}{{{cols}}}",
        "\\toprule",
        "Method & " + " & ".join(f"\\multicolumn{{2}}{{c}}{{{e}}}" for e in envs) + " \\\\",
        " & " + " & ".join("ours & paper (v3)" for _ in envs) + " \\\\",
        "\\midrule",
    ]
    for algo in algos:
        cells = []
        for env in envs:
            x = groups.get((algo, env))
            cells.append(f"{x.mean():.1f} $\\pm$ {x.std():.1f}" if x is not None else "--")
            cells.append(_reference(algo, env, "{:.1f} $\\pm$ {:.1f}", "$^\\dagger$", "--"))
        lines.append(f"{algo_label(algo)} & " + " & ".join(cells) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}"]
    return "\n".join(lines)


def _reference(algo: str, env: str, fmt: str, published_mark: str, missing: str) -> str:
    """The paper's figure for ``algo`` on ``env`` in ``fmt``; else tianshou's published one
    (:data:`PUBLISHED`) followed by ``published_mark``; else ``missing``."""
    paper = PAPER.get(algo, {}).get(_family(env))
    if paper:
        return fmt.format(*paper)
    published = PUBLISHED.get(algo, {}).get(_family(env))
    return fmt.format(*published) + published_mark if published else missing


def iqm_table(results: list[dict[str, Any]], metric: str = "best_return") -> str:
    algos, envs = _order(results)
    groups = _group(results, metric)
    rows = ["| method | " + " | ".join(envs) + " |", "|---|" + "---|" * len(envs)]
    for algo in algos:
        cells = []
        for env in envs:
            x = groups.get((algo, env))
            if x is None:
                cells.append("—")
                continue
            m, lo, hi = iqm_ci(x)
            cells.append(f"{m:.1f} [{lo:.1f}, {hi:.1f}]")
        rows.append(f"| {algo_label(algo)} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def welch_t(a: np.ndarray, b: np.ndarray) -> float:
    """Welch's t of the difference of means, t = (mean(b) − mean(a)) / √(s_a²/n_a + s_b²/n_b),
    s² the sample variances (ddof 1); NaN when both variances are 0. a: (n_a,), b: (n_b,)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    se = math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return float((b.mean() - a.mean()) / se) if se > 0 else float("nan")


def mean_difference_ci(
    a: np.ndarray, b: np.ndarray, reps: int = 10_000, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """A percentile bootstrap interval of mean(b) − mean(a), resampling each group's seeds
    with replacement (seeded, so a report regenerates the same figures). With few seeds it is
    narrower than a t interval would be. a: (n_a,), b: (n_b,)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    rng = np.random.default_rng(seed)
    diffs = b[rng.integers(0, len(b), size=(reps, len(b)))].mean(axis=1) - a[
        rng.integers(0, len(a), size=(reps, len(a)))
    ].mean(axis=1)
    tail = (1 - level) / 2
    return float(np.quantile(diffs, tail)), float(np.quantile(diffs, 1 - tail))


def permutation_p(
    a: np.ndarray, b: np.ndarray, max_exact: int = 200_000, reps: int = 100_000, seed: int = 0
) -> tuple[float, float]:
    """Two-sided permutation test of equal means. p = the share of splits of the pooled scores
    into groups of n_a and n_b whose |mean difference| is at least the observed one: every split
    when there are at most ``max_exact``, else ``reps`` seeded random ones. Returns (p, the
    smallest p any data could give with these group sizes: 2 / C(n_a + n_b, n_a) for equal
    sizes, 0.10 at three seeds each). a: (n_a,), b: (n_b,)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    pooled = np.concatenate([a, b])
    n, na = len(pooled), len(a)
    in_a = split_matrix(n, na, max_exact, reps, seed)
    total = len(in_a)
    sums_a = in_a.astype(np.float64) @ pooled
    diffs = np.abs((pooled.sum() - sums_a) / (n - na) - sums_a / na)
    observed = abs(b.mean() - a.mean())
    tol = 1e-9 * max(1.0, float(np.abs(pooled).max()))
    return float((diffs >= observed - tol).sum() / total), smallest_p(na, n - na)


def comparison_pairs(algos: Sequence[str]) -> list[tuple[str, str]]:
    """The pairs (A, B) of ``algos`` worth comparing: presets of one implementation (the same
    module: DDPG, MHDDPG, HDPG; TD3, MHTD3, HDTD3; ...), in registration order, and each
    algorithm beside its peer-library run (``sb3-X``)."""
    module = {a: ALGORITHMS[a].entry_point.partition(":")[0] for a in algos if a in ALGORITHMS}
    pairs = [
        (x, y)
        for i, x in enumerate(algos)
        for y in algos[i + 1 :]
        if x in module and module.get(y) == module[x]
    ]
    return pairs + [(a, f"sb3-{a}") for a in algos if f"sb3-{a}" in algos]


def _p_text(p: float) -> str:
    return f"{p:.2f}" if p >= 0.01 else f"{p:.1e}"


def comparison_table(results: list[dict[str, Any]], metric: str = "best_return") -> str:
    """One row per env and :func:`comparison_pairs` pair with at least two seeds on each side:
    B − A, Welch's t, the permutation p (with the smallest p the seed counts allow) and what
    these seeds can see (:mod:`rewdecomp.studies.power`, normal scores with the pair's pooled
    sd): the smallest difference the test detects with 80% power, and the seeds per method it
    would need to detect B − A so often were that the true difference."""
    algos, envs = _order(results)
    groups = _group(results, metric)
    rows = [
        "| env | comparison | difference of means | Welch's t | permutation p (smallest "
        "possible) | seeds | detectable (80% power) | seeds each to detect the difference |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for env in envs:
        for x, y in comparison_pairs(algos):
            a, b = groups.get((x, env)), groups.get((y, env))
            if a is None or b is None or min(len(a), len(b)) < 2:
                continue
            t = welch_t(a, b)
            p, smallest = permutation_p(a, b)
            sd = pooled_sd(list(a), list(b))
            detectable = detectable_difference(sd, len(a), len(b)) if sd > 0 else math.inf
            rows.append(
                f"| {env} | {algo_label(y)} − {algo_label(x)} | {b.mean() - a.mean():.1f} "
                f"| {'—' if math.isnan(t) else f'{t:.2f}'} | {_p_text(p)} ({_p_text(smallest)}) "
                f"| {len(b)} / {len(a)} | {'—' if math.isinf(detectable) else f'{detectable:.1f}'} "
                f"| {seeds_cell(float(b.mean() - a.mean()), sd)} |"
            )
    return "\n".join(rows) if len(rows) > 2 else ""


def seed_table(results: list[dict[str, Any]]) -> str:
    """One row per finished run: its best average test return and the env step of that
    evaluation, its final test return, and its training time (summed over resumptions)."""
    algos, envs = _order(results)
    done = [r for r in results if r.get("status") == "done"]
    done.sort(key=lambda r: (envs.index(r["env"]), algos.index(r["algo"]), r["seed"]))
    rows = [
        "| env | method | seed | best average test return (at step) | final test return "
        "| training time |",
        "|---|---|---|---|---|---|",
    ]
    for r in done:
        evals = r.get("evaluations") or []
        best_step = next((e["step"] for e in evals if e["mean"] == r["best_return"]), None)
        at = f" ({best_step:,})" if best_step is not None else ""
        wall = r.get("wall_time_s")
        minutes = f"{wall / 60:.0f} min" if wall is not None else "—"
        rows.append(
            f"| {r['env']} | {algo_label(r['algo'])} | {r['seed']} | {r['best_return']:.1f}{at} "
            f"| {r['final_return']:.1f} | {minutes} |"
        )
    return "\n".join(rows)


def runs_csv(results: list[dict[str, Any]]) -> str:
    fields = [
        "algo",
        "env",
        "seed",
        "status",
        "num_steps",
        "best_return",
        "final_return",
        "wall_time_s",
        "error",
    ]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    writer.writeheader()
    for r in results:
        writer.writerow({k: r.get(k) for k in fields})
    return buf.getvalue()


def algorithm_families(algos: Sequence[str]) -> list[list[str]]:
    """``algos`` grouped by implementation (DDPG, MHDDPG, HDPG; TD3, MHTD3, HDTD3; ...), each
    peer-library run ``sb3-X`` with X's family, in the order of each family's first member."""

    def family(algo: str) -> str:
        base = algo.removeprefix("sb3-")
        return ALGORITHMS[base].entry_point.partition(":")[0] if base in ALGORITHMS else algo

    groups: dict[str, list[str]] = {}
    for algo in algos:
        groups.setdefault(family(algo), []).append(algo)
    return list(groups.values())


CURVES_PER_PANEL = 5
"""Above this many algorithms on one env, the learning curves get one panel per family."""


def curve_panels(results: list[dict[str, Any]]) -> list[list[tuple[str, list[str]]]]:
    """The learning-curve figure's rows of panels (env, algorithms). An env gets one panel for
    all its algorithms, or one per :func:`algorithm_families` family when it has more than
    ``CURVES_PER_PANEL`` of them and more than one family. One row of all envs when no env
    splits; else one row per env."""
    algos, envs = _order(results)
    rows = []
    for env in envs:
        here = [a for a in algos if any(r["env"] == env and r["algo"] == a for r in results)]
        families = algorithm_families(here)
        split = len(here) > CURVES_PER_PANEL and len(families) > 1
        rows.append([(env, f) for f in families] if split else [(env, here)])
    return rows if any(len(row) > 1 for row in rows) else [[row[0] for row in rows]]


def plot_learning_curves(results: list[dict[str, Any]], path: Path) -> Path:
    """Mean test return over seeds, shaded +- std, one line per algorithm, in the panels of
    :func:`curve_panels` (the panels of a row share their y axis when they split one env)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    layout = curve_panels(results)
    splits = [len({env for env, _ in row}) < len(row) for row in layout]
    by_family = any(splits)
    cols = max(len(row) for row in layout)
    fig, axes = plt.subplots(
        len(layout),
        cols,
        figsize=(5 * cols, 3.6 * len(layout)),
        squeeze=False,
        sharey="row" if by_family else False,
    )
    for row, panels, split in zip(axes, layout, splits):
        for ax, (env, algos) in zip(row, panels):
            for algo in algos:
                curves = [
                    r["evaluations"]
                    for r in results
                    if r["env"] == env and r["algo"] == algo and r.get("evaluations")
                ]
                if not curves:
                    continue
                steps, mean, std = _stack(curves, lambda e: e["mean"])
                ax.plot(steps, mean, label=algo_label(algo))
                ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
            ax.set_title(f"{env}: the {algo_label(algos[0])} family" if split else env)
            ax.set_xlabel("env steps")
            ax.set_ylabel("test return")
            ax.grid(alpha=0.3)
            if by_family or ax is axes[0][0]:
                ax.legend(fontsize=8)
        for ax in row[len(panels) :]:
            ax.axis("off")
    fig.tight_layout()
    from rewdecomp.training.curves import save_figure

    return save_figure(fig, path, dpi=120)


def multihead_algos(results: list[dict[str, Any]], env: str) -> list[str]:
    """The algorithms run on ``env`` whose critic or value function has a head per component
    (``config["heads"] == "components"``: MHDDPG, HDPG, MH/HD-TD3, MH/HD-SAC, MH/HD-PPO), in the
    report's order. Records without a config (a peer library's runs) have none."""
    algos, _ = _order([r for r in results if r["env"] == env])
    heads = {r["algo"]: r.get("config", {}).get("heads") for r in results if r["env"] == env}
    return [a for a in algos if heads.get(a) == "components"]


def plot_components(
    results: list[dict[str, Any]], env: str, path: Path, algos: Sequence[str] | None = None
) -> Path | None:
    """Per-component test returns of each multi-head algorithm side by side (the paper's
    training-curve figure, middle and right panels: MHDDPG and HDPG), mean ± std over seeds;
    ``algos`` picks others. None when none of them ran on ``env``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if algos is None:
        algos = multihead_algos(results, env)
    present = [
        a
        for a in algos
        if any(r["algo"] == a and r["env"] == env and r.get("evaluations") for r in results)
    ]
    if not present:
        return None
    fig, axes = plt.subplots(1, len(present), figsize=(5 * len(present), 3.6), squeeze=False)
    for ax, algo in zip(axes[0], present):
        runs = [
            r for r in results if r["algo"] == algo and r["env"] == env and r.get("evaluations")
        ]
        names = runs[0]["components"]
        for k, name in enumerate(names):
            steps, mean, std = _stack(
                [r["evaluations"] for r in runs], lambda e, k=k: e["components"][k]
            )
            ax.plot(steps, mean, label=name)
            ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
        ax.set_title(f"{algo_label(algo)} on {env}: per-component test return")
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    from rewdecomp.training.curves import save_figure

    return save_figure(fig, path, dpi=120)


def _stack(curves: list[list[dict]], value) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = min(len(c) for c in curves)
    steps = np.array([e["step"] for e in curves[0][:n]])
    vals = np.array([[value(e) for e in c[:n]] for c in curves])
    return steps, vals.mean(axis=0), vals.std(axis=0)


def pooled_sections(results: list[dict[str, Any]]) -> list[str]:
    """The report's "Over the envs at once" sections: :func:`report_sections` for the
    :func:`comparison_pairs` of the learners that finished runs."""
    algos, _ = _order([r for r in results if r.get("status") == "done"])
    return report_sections(results, comparison_pairs(algos))


def write_report(out: str | os.PathLike[str], title: str = "MuJoCo comparison") -> dict[str, Path]:
    """Write tables (Markdown, LaTeX), the IQM table, CSV/JSON of every run and the plots into
    ``out``; return the paths written."""
    from rewdecomp.training.checkpoint import write_text_atomic

    out = Path(out)
    results = load_results(out)
    paths: dict[str, Path] = {}
    done = [r for r in results if r.get("status") == "done"]
    failed = [r for r in results if r.get("status") != "done"]
    versions = done[0].get("versions", {}) if done else {}
    md = [f"# {title}", ""]
    md.append(
        f"{len(done)} runs done, {len(failed)} failed. Ours: Gymnasium "
        f"{versions.get('gymnasium', '?')} envs as named in each column (MuJoCo "
        f"{versions.get('mujoco', '?')}); the paper's: gym v3 envs (mujoco-py), 1M steps, "
        "10 seeds. "
        "Figures are whatever the runs produced; ± is one standard deviation over seeds."
    )
    algos, _ = _order(done)
    budgets = sorted(
        {(r["algo"], r["steps"]) for r in done}, key=lambda b: (algos.index(b[0]), b[1])
    )
    if budgets:
        md.append(
            "Env steps per run: " + ", ".join(f"{algo_label(a)} {s:,}" for a, s in budgets) + "."
        )
    if any(r["algo"] in PUBLISHED and r["algo"] not in PAPER for r in done):
        md.append(
            'The paper has no TD3 or SAC rows: beside those, "(tianshou)" marks tianshou\'s '
            "published figures (gym v3, 1M steps, 10 seeds, the same metric; $^\\dagger$ in "
            "the LaTeX tables)."
        )
    for metric, label in METRICS.items():
        md += ["", f"## {label} (mean ± std over seeds)", "", markdown_table(results, metric)]
        md += [
            "",
            f"### {label}: interquartile mean [95% bootstrap CI over seeds]",
            "",
            iqm_table(results, metric),
        ]
        pairs = comparison_table(results, metric)
        if pairs:
            md += [
                "",
                f"### {label}: differences between methods",
                "",
                "B − A over seeds; Welch's t uses the sample variances; the permutation p is "
                "two-sided, over every split of the pooled seeds into two groups of those "
                "sizes. In brackets the smallest p those seed counts allow: a difference "
                "cannot be significant at 5% below it. Detectable: the smallest difference "
                "the same test finds at 5% in 80% of comparisons with these seed counts, "
                "simulated on normal scores with the pair's pooled sd; then the seeds per "
                "method it would need to find the observed difference so often, were that "
                "the true one (rewdecomp.studies.power).",
                "",
                pairs,
            ]
        tex = out / f"table_{metric}.tex"
        write_text_atomic(tex, latex_table(results, metric) + "\n")
        paths[f"latex_{metric}"] = tex
    pooled = pooled_sections(results)
    if pooled:
        md += [
            "",
            "## Over the envs at once",
            "",
            "Each pair's runs pooled over the envs (rewdecomp.studies.mujoco_table.across_envs): "
            "each run's return divided by the paper's figure for the pair's first learner on "
            "its env (the second's where the paper has none for the first), the difference "
            "averaged over envs with a stratified bootstrap interval, the probability that a "
            "run of B beats a run of A, a permutation test stratified "
            "by env and its simulated power.",
            *pooled,
        ]
    if done:
        md += ["", "## Per seed", "", seed_table(results)]
    if failed:
        md += ["", "## Failed runs", ""] + [f"- {r['key']}: {r.get('error', '?')}" for r in failed]
    if done:
        curves = plot_learning_curves(done, out / "learning_curves.png")
        md += ["", "## Learning curves", "", f"![learning curves]({curves.name})"]
        paths["learning_curves"] = curves
        for env in dict.fromkeys(r["env"] for r in done):
            p = plot_components(done, env, out / f"components_{env}.png")
            if p is not None:
                md += ["", f"![per-component curves {env}]({p.name})"]
                paths[f"components_{env}"] = p
    table = out / "table.md"
    write_text_atomic(table, "\n".join(md) + "\n")
    paths["markdown"] = table
    write_text_atomic(out / "runs.csv", runs_csv(results))
    slim = [{k: v for k, v in r.items() if k != "traceback"} for r in results]
    write_text_atomic(out / "runs.json", json.dumps(slim, indent=2, default=str))
    paths["csv"], paths["json"] = out / "runs.csv", out / "runs.json"
    return paths

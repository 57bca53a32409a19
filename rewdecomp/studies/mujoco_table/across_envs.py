"""Two learners over several envs at once: is B ahead of A across them?

One env's comparison over ten seeds sees only large gaps. Pooling envs gives more runs once the
scores share a scale: each run's return divided by a fixed reference for its env (the paper's
figure for learner A, else tianshou's, else B's: :func:`scale_algo`), so that 1.0 is the
reference's level. Over
the pooled runs: each learner's IQM with a stratified bootstrap interval (seeds resampled within
each env, as rliable does), the mean over envs of B − A with its stratified bootstrap interval,
the probability that a run of B beats one of A (rliable's probability of improvement), a
stratified permutation test (the labels swapped within each env only) and what that test can see
(:func:`stratified_power`, normal scores with each env's pooled sd).

    python -m rewdecomp.studies.mujoco_table.across_envs docs/results/paper-ppo-*-v5 \\
        --pair ppo hdppo --out docs/results/paper_ppo_across_envs.md
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.studies.iqm import iqm
from rewdecomp.studies.mujoco_table.published import METRICS, PAPER, PUBLISHED
from rewdecomp.studies.power import MOST_SEEDS, pooled_sd, split_matrix
from rewdecomp.training.checkpoint import write_text_atomic
from rewdecomp.training.registry import label as algo_label

#: Random splits per env that the stratified permutation test draws.
PERMUTATIONS = 20_000
#: Simulated comparisons, and splits per comparison, behind one power figure.
POWER_REPS, POWER_SPLITS = 400, 400

#: The paper's env families in its table's order.
FAMILIES = ("Hopper", "Walker2d", "HalfCheetah")
#: One env's normalised scores of learner A and learner B, shapes (n_a,) and (n_b,).
Pair = tuple[np.ndarray, np.ndarray]


def reference(algo: str, env: str) -> float:
    """The fixed scale of ``env``'s scores: the paper's figure for ``algo`` on the env's family
    (``Hopper-v5`` -> ``Hopper``), else tianshou's published one."""
    family = env.split("-")[0]
    figure = PAPER.get(algo, {}).get(family) or PUBLISHED.get(algo, {}).get(family)
    if not figure:
        raise ValueError(
            f"no published figure for {algo} on {family} to normalise {env}'s scores by; "
            f"expected one of the paper's algorithms {sorted(PAPER)} or tianshou's "
            f"{sorted(PUBLISHED)}"
        )
    return float(figure[0])


def scale_algo(a: str, b: str) -> str:
    """Whose published figure scales the pair (A, B): A's, else B's (MH-PPO against HD-PPO
    is scaled by HD-PPO's; the paper has no MH-PPO row)."""
    for algo in (a, b):
        if algo in PAPER or algo in PUBLISHED:
            return algo
    raise ValueError(
        f"no published figure for {a} or {b} to normalise the scores by; expected one of the "
        f"paper's algorithms {sorted(PAPER)} or tianshou's {sorted(PUBLISHED)}"
    )


def env_order(env: str) -> tuple[int, str]:
    """The paper's column order (Hopper, Walker2d, HalfCheetah), then any other env by name."""
    family = env.split("-")[0]
    return (FAMILIES.index(family) if family in FAMILIES else len(FAMILIES), env)


def normalised_pairs(
    results: list[dict[str, Any]], a: str, b: str, metric: str = "best_return"
) -> dict[str, Pair]:
    """Per env with at least two finished runs of each learner: (A's, B's) ``metric`` divided
    by the :func:`reference` of :func:`scale_algo` on that env. A seed that appears twice, or
    a learner whose runs on one env have different budgets, is an error: pooling them would
    count or mix runs."""
    scores: dict[tuple[str, str], list[float]] = {}
    seen: set[tuple[str, str, int]] = set()
    budgets: dict[tuple[str, str], set[int]] = {}
    for r in results:
        if r.get("status") == "done" and r["algo"] in (a, b) and r.get(metric) is not None:
            run = (r["env"], r["algo"], r["seed"])
            if run in seen:
                raise ValueError(f"{'/'.join(map(str, run))} appears twice; expected each run once")
            seen.add(run)
            scores.setdefault((r["env"], r["algo"]), []).append(float(r[metric]))
            if "steps" in r:
                budgets.setdefault((r["env"], r["algo"]), set()).add(int(r["steps"]))
    for (env, algo), steps in budgets.items():
        if len(steps) > 1:
            raise ValueError(
                f"{algo} on {env} has runs of {sorted(steps)} env steps; expected one budget "
                "per learner and env"
            )
    pairs = {}
    for env in sorted({e for e, _ in scores}, key=env_order):
        x, y = scores.get((env, a), []), scores.get((env, b), [])
        if min(len(x), len(y)) >= 2:
            scale = reference(scale_algo(a, b), env)
            pairs[env] = (np.array(x) / scale, np.array(y) / scale)
    return pairs


def mean_difference(pairs: Sequence[Pair]) -> float:
    """Δ = (1/E) Σ_e (mean(b_e) − mean(a_e)): the mean over E envs of B − A, each env weighted
    alike whatever its seed counts."""
    return float(np.mean([b.mean() - a.mean() for a, b in pairs]))


def _resample(x: np.ndarray, reps: int, rng: np.random.Generator) -> np.ndarray:
    """(reps, n): ``x`` resampled with replacement, one row per bootstrap draw."""
    return x[rng.integers(0, len(x), size=(reps, len(x)))]


def stratified_iqm_ci(
    groups: Sequence[np.ndarray], reps: int = 2_000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(IQM of the pooled scores, low, high): a percentile bootstrap interval that resamples
    seeds within each env's group and pools the draws. groups: E arrays of shape (n_e,)."""
    rng = np.random.default_rng(seed)
    draws = np.concatenate([_resample(g, reps, rng) for g in groups], axis=1)  # (reps, Σ n_e)
    stats = np.array([iqm(row) for row in draws])
    tail = (1 - level) / 2
    pooled = np.concatenate(list(groups))
    return iqm(pooled), float(np.quantile(stats, tail)), float(np.quantile(stats, 1 - tail))


def stratified_difference_ci(
    pairs: Sequence[Pair], reps: int = 10_000, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """A percentile bootstrap interval of :func:`mean_difference`, each env's two groups
    resampled on their own."""
    rng = np.random.default_rng(seed)
    diffs = np.mean(
        [_resample(b, reps, rng).mean(1) - _resample(a, reps, rng).mean(1) for a, b in pairs],
        axis=0,
    )
    tail = (1 - level) / 2
    return float(np.quantile(diffs, tail)), float(np.quantile(diffs, 1 - tail))


def _wins(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The share of run pairs (one of A, one of B) in which B scores higher, ties counting
    half, per row. a: (R, n_a), b: (R, n_b). Returns (R,)."""
    diff = b[:, None, :] - a[:, :, None]  # (R, n_a, n_b)
    return ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(1, 2))


def probability_of_improvement(pairs: Sequence[Pair]) -> float:
    """P(B > A) = (1/E) Σ_e (1 / (n_a n_b)) Σ_i Σ_j [b_j > a_i] + ½ [b_j = a_i]: the chance
    that a run of B beats a run of A on an env drawn at random (rliable's probability of
    improvement; 0.5 is no difference)."""
    return float(np.mean([_wins(a[None], b[None])[0] for a, b in pairs]))


def improvement_ci(
    pairs: Sequence[Pair], reps: int = 2_000, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """A percentile bootstrap interval of :func:`probability_of_improvement`, each env's two
    groups resampled on their own."""
    rng = np.random.default_rng(seed)
    draws = np.mean(
        [_wins(_resample(a, reps, rng), _resample(b, reps, rng)) for a, b in pairs], axis=0
    )
    tail = (1 - level) / 2
    return float(np.quantile(draws, tail)), float(np.quantile(draws, 1 - tail))


def _split_differences(scores: np.ndarray, in_a: np.ndarray) -> np.ndarray:
    """mean(B) − mean(A) of each split of each row. scores: (R, n) pooled scores of one env;
    in_a: (S, n) boolean mask of group A per split. Returns (R, S)."""
    n_a = int(in_a[0].sum())
    sums_a = scores @ in_a.T.astype(np.float64)
    return (scores.sum(axis=1, keepdims=True) - sums_a) / (scores.shape[1] - n_a) - sums_a / n_a


def stratified_permutation_p(
    pairs: Sequence[Pair], reps: int = PERMUTATIONS, seed: int = 0
) -> float:
    """Two-sided stratified permutation test of Δ = 0 (:func:`mean_difference`): ``reps``
    seeded draws, each splitting every env's pooled scores at random into groups of its own
    n_a and n_b; p = (1 + #{|Δ_draw| >= |Δ|}) / (1 + reps)."""
    total = np.zeros(reps)
    for e, (a, b) in enumerate(pairs):
        pooled = np.concatenate([a, b])
        in_a = split_matrix(len(pooled), len(a), 0, reps, seed + e)
        total += _split_differences(pooled[None, :], in_a)[0]
    draws = np.abs(total / len(pairs))
    observed = abs(mean_difference(pairs))
    tol = 1e-9 * max(1.0, observed)
    return float((1 + (draws >= observed - tol).sum()) / (1 + reps))


def stratified_power(
    shift: float,
    sds: Sequence[float],
    sizes: Sequence[tuple[int, int]],
    alpha: float = 0.05,
    reps: int = POWER_REPS,
    splits: int = POWER_SPLITS,
    seed: int = 0,
) -> float:
    """The share of ``reps`` simulated comparisons in which :func:`stratified_permutation_p`
    (``splits`` draws) gives p <= ``alpha``, when env e's A scores are normal with sd
    ``sds[e]`` and its B scores the same shifted by ``shift`` (in normalised units, the same
    in every env); ``sizes[e]`` = (n_a, n_b). Seeded: the same arguments, the same power."""
    rng = np.random.default_rng(seed)
    total = np.zeros((reps, splits))
    observed = np.zeros(reps)
    for e, (sd, (n_a, n_b)) in enumerate(zip(sds, sizes)):
        scores = sd * rng.standard_normal((reps, n_a + n_b))
        scores[:, n_a:] += shift
        in_a = split_matrix(n_a + n_b, n_a, 0, splits, seed + 1 + e)
        total += _split_differences(scores, in_a)
        observed += scores[:, n_a:].mean(axis=1) - scores[:, :n_a].mean(axis=1)
    total, observed = np.abs(total / len(sds)), np.abs(observed / len(sds))
    p = (1 + (total >= observed[:, None] - 1e-12).sum(axis=1)) / (1 + splits)
    return float((p <= alpha).mean())


def detectable_shift(
    sds: Sequence[float], sizes: Sequence[tuple[int, int]], alpha: float = 0.05, power: float = 0.8
) -> float:
    """The smallest common shift (normalised units, to 1% of the largest sd) that
    :func:`stratified_power` detects in a share ``power`` of comparisons; ``inf`` when no
    shift up to 64 sd does."""
    step = max(sds)
    if step <= 0:
        return math.inf
    low, high = 0.0, step
    while stratified_power(high, sds, sizes, alpha) < power:
        low, high = high, 2 * high
        if high > 64 * step:
            return math.inf
    while high - low > 0.01 * step:
        mid = (low + high) / 2
        low, high = (low, mid) if stratified_power(mid, sds, sizes, alpha) >= power else (mid, high)
    return high


def seeds_to_detect(
    shift: float, sds: Sequence[float], alpha: float = 0.05, power: float = 0.8
) -> int | None:
    """The fewest seeds per learner and env with which the stratified test detects a true
    common shift ``shift`` in a share ``power`` of comparisons; ``None`` above MOST_SEEDS or
    with no shift to detect."""
    if shift == 0 or max(sds) <= 0:
        return None

    def enough(n: int) -> bool:
        return stratified_power(abs(shift), sds, [(n, n)] * len(sds), alpha) >= power

    if not enough(MOST_SEEDS):
        return None
    low, high = 1, MOST_SEEDS
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (low, mid) if enough(mid) else (mid, high)
    return high


def across_envs_lines(
    results: list[dict[str, Any]], a: str, b: str, metric: str = "best_return", level: int = 2
) -> list[str]:
    """A markdown section for ``metric`` (its heading at ``level``): per env the normalised
    means, per learner the pooled IQM, and the stratified comparison of B against A with its
    power."""
    pairs = normalised_pairs(results, a, b, metric)
    if len(pairs) < 2:
        raise ValueError(
            f"{algo_label(b)} against {algo_label(a)} across envs needs at least two envs with "
            f"two finished runs of each; found {sorted(pairs) or 'none'}"
        )
    la, lb = algo_label(a), algo_label(b)
    scale = scale_algo(a, b)
    ls = algo_label(scale)
    lines = [
        f"{'#' * level} {lb} − {la}: {METRICS[metric]}, each run's divided by the paper's {ls} "
        "on its env",
        "",
        f"| env | the paper's {ls} | {la} (mean ± sd) | {lb} (mean ± sd) | {lb} − {la} | seeds |",
        "|---|---|---|---|---|---|",
    ]
    for env, (x, y) in pairs.items():
        lines.append(
            f"| {env} | {reference(scale, env):.1f} | {x.mean():.3f} ± {x.std(ddof=1):.3f} | "
            f"{y.mean():.3f} ± {y.std(ddof=1):.3f} | {y.mean() - x.mean():+.3f} | "
            f"{len(y)} / {len(x)} |"
        )
    lines += ["", "| learner | runs (envs) | IQM [95% stratified bootstrap CI] |", "|---|---|---|"]
    for label, index in ((la, 0), (lb, 1)):
        groups = [pair[index] for pair in pairs.values()]
        m, lo, hi = stratified_iqm_ci(groups)
        lines.append(
            f"| {label} | {sum(map(len, groups))} ({len(groups)}) | {m:.3f} [{lo:.3f}, {hi:.3f}] |"
        )
    values = list(pairs.values())
    delta = mean_difference(values)
    lo, hi = stratified_difference_ci(values)
    win_lo, win_hi = improvement_ci(values)
    sds = [pooled_sd(list(x), list(y)) for x, y in values]
    sizes = [(len(x), len(y)) for x, y in values]
    detectable = detectable_shift(sds, sizes)
    needed = seeds_to_detect(delta, sds)
    lines += [
        "",
        "| comparison | mean over envs of the difference [95% CI] | "
        f"P({lb} > {la}) [95% CI] | stratified permutation p | "
        "detectable (80% power) | seeds per env each to detect the difference |",
        "|---|---|---|---|---|---|",
        f"| {lb} − {la} | {delta:+.3f} [{lo:+.3f}, {hi:+.3f}] | "
        f"{probability_of_improvement(values):.2f} [{win_lo:.2f}, {win_hi:.2f}] | "
        f"{stratified_permutation_p(values):.3f} | "
        f"{'—' if math.isinf(detectable) else f'{detectable:.3f}'} | "
        f"{'—' if delta == 0 else (f'> {MOST_SEEDS}' if needed is None else needed)} |",
    ]
    return lines


def across_envs_markdown(results: list[dict[str, Any]], pairs: Sequence[tuple[str, str]]) -> str:
    """The whole file: what it shows and how, then a section per pair (A, B) and metric."""
    if not pairs:
        raise ValueError("no pair of learners to compare; expected at least one (A, B)")
    labels = [(algo_label(a), algo_label(b)) for a, b in pairs]
    title = (
        f"{labels[0][1]} against {labels[0][0]}"
        if len(pairs) == 1
        else ", ".join(f"{lb} against {la}" for la, lb in labels)
    )
    lines = [
        "<!-- generated by python -m rewdecomp.studies.mujoco_table.across_envs -->",
        "",
        f"# {title} over the envs at once",
        "",
        "Each run's return divided by the paper's figure for the first learner of the pair on "
        "its env (the second's where the paper has none for the first; v3; 1.0 is that "
        "level), so that the envs share one scale. IQM intervals and "
        "the difference's interval resample seeds within each env (10,000 draws for the "
        "difference, 2,000 for an IQM); the difference is the mean over envs of each env's "
        "difference of means, every env weighted alike. P(B > A): the chance that a run of B "
        "beats a run of A on an env drawn at random (rliable's probability of improvement; "
        "0.5 is none; 2,000 stratified draws for its interval). The stratified permutation "
        "test swaps "
        f"the labels within each env only ({PERMUTATIONS:,} seeded draws, two-sided). "
        "Detectable: the smallest difference, the same in every env, that the test finds in 80% "
        "of comparisons at these seed counts, simulated on normal scores with each env's pooled "
        "sd; seeds per env: how many per learner and env it would need to find the observed "
        "difference that often, were it the true one.",
    ]
    for a, b in pairs:
        for metric in METRICS:
            lines += ["", *across_envs_lines(results, a, b, metric)]
    return "\n".join(lines) + "\n"


def score_profile(
    groups: Sequence[np.ndarray], taus: np.ndarray, reps: int = 2_000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A performance profile (rliable's): F(τ) = (1/E) Σ_e (1/n_e) Σ_i [x_ei > τ], the share
    of runs above each normalised score τ with every env weighted alike, and its 95% band over
    ``reps`` stratified bootstrap draws. groups: E arrays of shape (n_e,); taus: (T,).
    Returns three arrays of shape (T,): the profile, the band's low and high edges."""
    rng = np.random.default_rng(seed)

    def above(x: np.ndarray) -> np.ndarray:  # (..., n) -> (..., T)
        return (x[..., None] > taus).mean(axis=-2)

    profile = np.mean([above(g) for g in groups], axis=0)
    draws = np.mean([above(_resample(g, reps, rng)) for g in groups], axis=0)  # (reps, T)
    return profile, np.quantile(draws, 0.025, axis=0), np.quantile(draws, 0.975, axis=0)


def plot_profiles(
    results: list[dict[str, Any]], pairs: Sequence[tuple[str, str]], path: str | os.PathLike[str]
) -> Path:
    """One panel per pair (A, B) and metric: both learners' :func:`score_profile` over the envs
    both ran on, the scores divided by the paper's figure for :func:`scale_algo`, with their
    95% bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rewdecomp.training.curves import save_figure

    fig, axes = plt.subplots(
        len(pairs), len(METRICS), figsize=(5 * len(METRICS), 3.4 * len(pairs)), squeeze=False
    )
    for row, (a, b) in zip(axes, pairs):
        for ax, (metric, label) in zip(row, METRICS.items()):
            per_env = normalised_pairs(results, a, b, metric)
            everything = np.concatenate([np.concatenate(pair) for pair in per_env.values()])
            taus = np.linspace(everything.min(), everything.max(), 200)
            for index, algo in ((0, a), (1, b)):
                curve, low, high = score_profile([pair[index] for pair in per_env.values()], taus)
                ax.plot(taus, curve, label=algo_label(algo))
                ax.fill_between(taus, low, high, alpha=0.2)
            ax.set_title(f"{label}, {len(per_env)} envs", fontsize=10)
            ax.set_xlabel(f"score / the paper's {algo_label(scale_algo(a, b))} figure (τ)")
            ax.set_ylabel("share of runs above τ")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def report_sections(results: list[dict[str, Any]], pairs: Sequence[tuple[str, str]]) -> list[str]:
    """What a grid's report (``table.md``) adds when it ran several envs: for each of
    ``pairs`` (A, B) of which one learner has a published figure and that has two runs of
    each on at least two envs, the sections of :func:`across_envs_lines`, one heading level
    down; empty when no pair has."""
    lines: list[str] = []
    for a, b in pairs:
        if not any(x in PAPER or x in PUBLISHED for x in (a, b)):
            continue
        if len(normalised_pairs(results, a, b)) < 2:
            continue
        for metric in METRICS:
            lines += ["", *across_envs_lines(results, a, b, metric, level=3)]
    return lines


def read_runs(folders: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """The records of each folder's ``runs.json``."""
    records: list[dict[str, Any]] = []
    for folder in folders:
        path = Path(folder) / "runs.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no runs.json (a report folder of mujoco_table.py)")
        records += json.loads(path.read_text())
    return records


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rewdecomp.studies.mujoco_table.across_envs",
        description="Learner B against learner A over several report folders' envs at once.",
    )
    parser.add_argument("folders", nargs="+", help="report folders, each with a runs.json")
    parser.add_argument(
        "--pair",
        nargs=2,
        action="append",
        required=True,
        metavar=("A", "B"),
        help="B against A, scored by the paper's A figure, else B's (repeatable): ppo hdppo",
    )
    parser.add_argument("--out", required=True, help="the markdown file to write")
    parser.add_argument("--figure", help="also draw the pairs' performance profiles (a PNG)")
    args = parser.parse_args(argv)
    runs, pairs = read_runs(args.folders), [tuple(p) for p in args.pair]
    text = across_envs_markdown(runs, pairs)
    if args.figure:
        figure = plot_profiles(runs, pairs, args.figure)
        relative = os.path.relpath(figure, Path(args.out).resolve().parent)
        text += f"\n![performance profiles: the share of runs above each score]({relative})\n"
        print(figure)
    write_text_atomic(Path(args.out), text)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

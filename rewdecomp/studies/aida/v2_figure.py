"""The comparison over seeds in one picture: each learner's test return against environment
steps (every seed, and the mean over seeds), and the distance each seed's selected policy walks.

    runs = comparison_runs("docs/results/aida")
    curves = v2_curves(runs, V2_ALGOS)
    plot_v2_comparison(curves, v2_distances(runs), "docs/results/aida/v2_curves.png")

(``comparison_runs``: rewdecomp.studies.aida.seed_challenges; ``v2_distances``:
rewdecomp.studies.aida.training_report.)
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def v2_curves(
    runs: Sequence[Path], algos: Sequence[str]
) -> dict[str, dict[int, tuple[list[int], list[float]]]]:
    """``algo -> seed -> (evaluation steps, mean test returns)`` from each run's metrics.json,
    the learners in the order of ``algos``; runs without evaluations are left out."""
    out: dict[str, dict[int, tuple[list[int], list[float]]]] = {a: {} for a in algos}
    for folder in runs:
        config = json.loads((folder / "config.json").read_text())
        evaluations = json.loads((folder / "metrics.json").read_text()).get("evaluations") or []
        if not evaluations:
            continue
        steps = [int(e["step"]) for e in evaluations]
        returns = [float(e["mean"]) for e in evaluations]
        out.setdefault(config["algo"], {})[int(config["seed"])] = (steps, returns)
    return {algo: seeds for algo, seeds in out.items() if seeds}


def mean_curve(curves: dict[int, tuple[list[int], list[float]]]) -> tuple[np.ndarray, np.ndarray]:
    """The steps every seed evaluated at, and the mean return over seeds at each of them."""
    common = sorted(set.intersection(*(set(steps) for steps, _ in curves.values())))
    per_seed = [
        [dict(zip(steps, returns, strict=True))[s] for s in common]
        for steps, returns in curves.values()
    ]
    return np.asarray(common), np.mean(np.asarray(per_seed), axis=0)


def _seeds(n: int) -> str:
    return f"{n} seed" if n == 1 else f"{n} seeds"


def plot_v2_comparison(
    curves: dict[str, dict[int, tuple[list[int], list[float]]]],
    distances: dict[str, dict[int, float]],
    path: str | os.PathLike[str],
    variant: str = "AIDA v2",
) -> Path:
    """Left: test return against steps, a thin line per seed and a thick one for the mean over
    seeds, one colour per learner. Right: each seed's selected policy's distance in its
    confirmation trials (a dot) and the mean over seeds (a bar) per learner, the 1 m a
    successful walk needs dashed; ``variant`` names the reward in the title. Written atomically
    as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rewdecomp.training.curves import save_figure

    if not curves:
        raise ValueError("no run with evaluations to plot")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.8), width_ratios=(2, 1))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (algo, per_seed) in enumerate(curves.items()):
        colour = colours[i % len(colours)]
        for steps, returns in per_seed.values():
            left.plot(steps, returns, color=colour, lw=0.7, alpha=0.35)
        steps, mean = mean_curve(per_seed)
        left.plot(
            steps, mean, color=colour, lw=2.0, label=f"{algo.upper()} ({_seeds(len(per_seed))})"
        )
    left.xaxis.set_major_formatter(lambda x, _: f"{x / 1000:g}k")
    left.set_xlabel("environment steps")
    left.set_ylabel("test return (5 episodes)")
    left.grid(alpha=0.3)
    left.legend(fontsize=8)
    algos = [a for a in curves if a in distances]
    for i, algo in enumerate(algos):
        values = list(distances[algo].values())
        colour = colours[list(curves).index(algo) % len(colours)]
        right.bar(i, float(np.mean(values)), color=colour, alpha=0.35, width=0.6)
        right.scatter(np.full(len(values), i), values, color=colour, zorder=3, s=18)
    right.set_xticks(range(len(algos)), [a.upper() for a in algos])
    right.set_ylabel("selected policy: distance in 10 s (m)")
    right.axhline(1.0, color="grey", lw=0.8, ls="--")
    right.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{variant}, 18 x 7 cm soles: the learners over seeds")
    fig.tight_layout()
    return save_figure(fig, path, metadata={"Software": None})

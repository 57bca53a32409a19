"""Training curves read back from a run's TensorBoard event files, and the per-component figure."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.training.checkpoint import atomic_file


def read_scalars(logdir: str | os.PathLike[str], tags: Sequence[str]) -> dict[str, np.ndarray]:
    """``tag -> array (n, 2)`` of (step, value) from the event files under ``logdir`` (all of a
    resumed run's files; a step written twice keeps its last value). Missing tags are empty."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    if not Path(logdir).is_dir():
        raise FileNotFoundError(f"no run folder {logdir} (expected TensorBoard event files there)")
    acc = EventAccumulator(str(logdir), size_guidance={"scalars": 0})
    acc.Reload()
    have = set(acc.Tags().get("scalars", []))
    out = {}
    for tag in tags:
        points = {e.step: e.value for e in acc.Scalars(tag)} if tag in have else {}
        steps = sorted(points)
        out[tag] = np.array([[s, points[s]] for s in steps], dtype=np.float64).reshape(-1, 2)
    return out


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` points (shape of ``x``)."""
    if len(x) == 0:
        return x
    c = np.cumsum(np.insert(np.asarray(x, np.float64), 0, 0.0))
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def component_curve_tags(names: Sequence[str]) -> list[str]:
    """The tags :func:`plot_component_curves` and :func:`component_rise` read: every
    component's training and test returns, and the episode lengths."""
    tags = [f"train/component_return/{n}" for n in names]
    tags += [f"eval/component_return/{n}" for n in names]
    return [*tags, "train/episode_length", "eval/episode_length"]


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 110, **savefig: Any) -> Path:
    """Write a Matplotlib figure to ``path`` atomically (a temporary file, then a rename), and
    close it; ``savefig`` goes to ``Figure.savefig``."""
    import matplotlib.pyplot as plt

    path = Path(path)
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=dpi, **savefig)
    plt.close(fig)
    return path


def _save_panels(fig, axes, used: int, title: str, path: str | os.PathLike[str]) -> Path:
    """Blank the unused panels, legend the first, title, and write the figure atomically."""

    for ax in list(axes.flat)[used:]:
        ax.axis("off")
    axes[0][0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_component_curves(
    logdir: str | os.PathLike[str],
    names: Sequence[str],
    path: str | os.PathLike[str],
    title: str = "",
    window: int = 100,
    data: dict[str, np.ndarray] | None = None,
) -> Path:
    """One panel per reward component: each training episode's return of that component (faint),
    its moving average over ``window`` episodes, and the deterministic test episodes' mean (dots);
    a last panel with the episode length. Written as a PNG at ``path``. ``data``: the
    :func:`read_scalars` of ``logdir`` for :func:`component_curve_tags`, if already read."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if data is None:
        data = read_scalars(logdir, component_curve_tags(names))
    panels = [*names, "episode length"]
    cols = 4 if len(panels) > 6 else 3
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows), squeeze=False)
    for ax, name in zip(axes.flat, panels):
        key = "episode_length" if name == "episode length" else f"component_return/{name}"
        train, test = data[f"train/{key}"], data[f"eval/{key}"]
        if len(train):
            ax.plot(train[:, 0], train[:, 1], color="tab:blue", alpha=0.15, lw=0.5)
            ax.plot(
                train[:, 0], moving_average(train[:, 1], window), color="tab:blue", label="train"
            )
        if len(test):
            ax.plot(test[:, 0], test[:, 1], "o-", color="tab:orange", ms=3, label="test")
        ax.set_title(name)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    return _save_panels(fig, axes, len(panels), title, path)


def component_rise(
    logdir: str | os.PathLike[str],
    names: Sequence[str],
    window: int = 100,
    fraction: float = 0.5,
    data: dict[str, np.ndarray] | None = None,
) -> dict[str, dict[str, float | int | None]]:
    """When each component's training return rises (the paper's component-reward figure read
    as numbers): per component, the moving average over ``window`` episodes at its start (the
    first full window) and at its best, and the first episode (1-based, and its env step) at
    which the average has covered ``fraction`` of the way from start to best. ``episode`` is None
    when the average never rises above its start.

    Episodes are those logged as ``train/component_return/<name>``; with vector envs, episodes
    that end at the same env step share one point, so counts are a lower bound. ``data``: the
    :func:`read_scalars` of ``logdir`` holding those tags, if already read."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    if data is None:
        data = read_scalars(logdir, [f"train/component_return/{n}" for n in names])
    out: dict[str, dict[str, float | int | None]] = {}
    for name in names:
        curve = data[f"train/component_return/{name}"]
        if len(curve) == 0:
            raise ValueError(f"{logdir} has no train/component_return/{name} (unknown component?)")
        avg = moving_average(curve[:, 1], window)
        first = min(window, len(avg)) - 1
        start, best = float(avg[first]), float(avg[first:].max())
        episode = step = None
        if best > start:
            i = first + int(np.argmax(avg[first:] >= start + fraction * (best - start)))
            episode, step = i + 1, int(curve[i, 0])
        out[name] = {
            "start": start,
            "best": best,
            "episode": episode,
            "step": step,
            "episodes": len(curve),
        }
    return out


def curve_summary(
    data: dict[str, np.ndarray], names: Sequence[str], window: int = 100, points: int = 500
) -> dict[str, dict[str, list[float]]]:
    """Each component's training curve as it can be stored beside a run (``curves.json``) and
    overlaid with other runs' (:func:`plot_component_comparison`): the moving average over
    ``window`` episodes at up to ``points`` episodes spread evenly over the run, with their
    1-based episode numbers and env steps. ``data``: :func:`read_scalars` for the tags
    ``train/component_return/<name>``."""
    out: dict[str, dict[str, list[float]]] = {}
    for name in names:
        curve = data.get(f"train/component_return/{name}", np.zeros((0, 2)))
        if len(curve) == 0:
            raise ValueError(f"no train/component_return/{name} to summarise (unknown component?)")
        avg = moving_average(curve[:, 1], window)
        idx = np.unique(np.linspace(0, len(avg) - 1, min(points, len(avg))).round().astype(int))
        out[name] = {
            "episode": (idx + 1).tolist(),
            "step": curve[idx, 0].astype(int).tolist(),
            "average": [round(float(v), 5) for v in avg[idx]],
        }
    return out


def weight_summary(
    data: dict[str, np.ndarray], names: Sequence[str], points: int = 200
) -> dict[str, dict[str, Any]]:
    """Each component's weight m_k as the run logged it (TensorBoard ``weights/<name>``) at up
    to ``points`` logs spread evenly over the run, and the band it moved in: its smallest and
    largest value and those after the first recomputation (m_k = 1 until then)
    (``weights.json`` of examples/train_aida.py; docs/equations.md bounds the band)."""
    out: dict[str, dict[str, Any]] = {}
    for name in names:
        curve = data.get(f"weights/{name}", np.zeros((0, 2)))
        if len(curve) == 0:
            raise ValueError(f"no weights/{name} to summarise (a learner without weights?)")
        idx = np.unique(np.linspace(0, len(curve) - 1, min(points, len(curve))).round().astype(int))
        m = curve[:, 1]
        moved = m[np.argmax(m != 1.0) :] if (m != 1.0).any() else m
        out[name] = {
            "step": curve[idx, 0].astype(int).tolist(),
            "m": [round(float(v), 5) for v in m[idx]],
            "min": round(float(moved.min()), 5),
            "max": round(float(moved.max()), 5),
            "final": round(float(m[-1]), 5),
        }
    return out


def critic_summary(
    data: dict[str, np.ndarray],
    heads: Sequence[str],
    bounds: tuple[Sequence[float], Sequence[float]],
    points: int = 100,
) -> dict[str, dict[str, Any]]:
    """Each critic head's mean Q(s, a) over its training batches (TensorBoard ``q/<head>``) at
    up to ``points`` logs spread evenly over the run, beside the range of discounted returns its
    rewards allow (``bounds``, :func:`rewdecomp.returns.return_bounds`; None where unbounded),
    and the share of the logged values outside it: a head whose values leave that range has
    learned a bootstrap error, not a return (``critic.json`` of examples/train_aida.py)."""
    out: dict[str, dict[str, Any]] = {}
    for head, low, high in zip(heads, *bounds):
        curve = data.get(f"q/{head}", np.zeros((0, 2)))
        if len(curve) == 0:
            raise ValueError(f"no q/{head} to summarise (a learner without Q heads?)")
        idx = np.unique(np.linspace(0, len(curve) - 1, min(points, len(curve))).round().astype(int))
        q = curve[:, 1]
        outside = (q < low) | (q > high)
        out[head] = {
            "step": curve[idx, 0].astype(int).tolist(),
            "q": [round(float(v), 4) for v in q[idx]],
            "bounds": [None if not np.isfinite(b) else round(float(b), 4) for b in (low, high)],
            "outside": round(float(outside.mean()), 4),
            "final": round(float(q[-1]), 4),
        }
    return out


def plot_component_comparison(
    curves: dict[str, dict[str, dict[str, list[float]]]],
    path: str | os.PathLike[str],
    title: str = "",
    x: str = "episode",
) -> Path:
    """The paper's component-reward figure for several runs: one panel per component, one line
    per run (``label -> curve_summary(...)``, e.g. read from each run's ``curves.json``), its
    moving-average return against ``x`` ("episode" or "step"). Written as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if x not in ("episode", "step"):
        raise ValueError(f"x must be 'episode' or 'step', got {x!r}")
    if not curves:
        raise ValueError("no runs to compare")
    names = list(next(iter(curves.values())))
    for label, per in curves.items():
        if list(per) != names:
            raise ValueError(f"run {label} has components {list(per)}, the first run {names}")
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.9 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        for label, per in curves.items():
            ax.plot(per[name][x], per[name]["average"], label=label, lw=1.2)
        ax.set_title(name)
        ax.set_xlabel("training episode" if x == "episode" else "environment steps")
        ax.grid(alpha=0.3)
    return _save_panels(fig, axes, len(names), title, path)


def rise_markdown(rises: dict[str, dict[str, dict[str, float | int | None]]]) -> str:
    """``run -> component_rise(...)`` as one table: per run and component, the episode (env step)
    of the rise, and start -> best of the moving average."""
    names = list(next(iter(rises.values())))
    lines = ["| run | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for run, per in rises.items():
        cells = []
        for n in names:
            r = per[n]
            when = "never" if r["episode"] is None else f"ep {r['episode']:,} ({r['step']:,} steps)"
            cells.append(f"{when}: {r['start']:.2f} → {r['best']:.2f}")
        lines.append(f"| {run} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"

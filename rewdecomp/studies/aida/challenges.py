"""The paper's three AIDA challenges (push recovery, obstacles, slopes) for any controller,
and ``flat``: 10 s of walking on flat ground.

A controller is ``"zmp"`` (the ZMP walker closed on the measured state: capture-point step
adjustment, early landing and a high-passed DCM error, in a deep crouch; docs/zmp.md),
``"zmp-tall"`` (the same at a 0.27 m pelvis, the baseline until 2026-12-18), ``"zmp-step"`` (the
first closed loop: step adjustment only), ``"zmp-open"`` (the open-loop ZMP walker), ``"stand"``
(holds the stand pose) or the path of a trained policy's checkpoint, with robot options after
"@" (:func:`parse_controller`). Each (challenge, setting)
is run over seeded trials in worker processes; success rates come with Wilson 95% confidence
intervals. Success is the paper's, made measurable (:func:`trial_success`): standing still
succeeds in none of them.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.control.zmp import WALKERS
from rewdecomp.envs.aida import sole_scales
from rewdecomp.envs.aida_model import BENCHMARK_SOLE_SCALE, sole_size_cm
from rewdecomp.envs.push_training import PUSH_DIRECTIONS as PUSH_DIRECTIONS
from rewdecomp.envs.push_training import trial_kwargs
from rewdecomp.studies.aida.gait_metrics import METRIC_KEYS, GaitTrace, straight_walk
from rewdecomp.studies.aida.gait_metrics import STRAIGHT_LIMITS as STRAIGHT_LIMITS

PUSH_FORCES = (6.0, 8.0, 10.0, 12.0, 14.0)
OBSTACLE_HEIGHTS_CM = (0.6, 0.8, 1.0, 1.2, 1.4)
SLOPES_DEG = (3.0, 6.0, 9.0, 12.0, 15.0)
ENV_ID = "rewdecomp/AidaWalk-v2"  # zmp and stand; a policy runs on the id it was trained on
CHALLENGES = ("push", "obstacle", "slope", "flat")
#: what every trial's env has, whatever the controller was trained with: +-1 cm pelvis CoM offsets.
TRIAL_ENV: dict[str, Any] = {"com_offset": 0.01}
#: Push directions the paper pools as "sideward".
SIDEWARD = ("left", "right")
UNITS = {"push": "N", "obstacle": "cm", "slope": "deg", "flat": ""}
#: Minimum forward distance (m) in 10 s for a success: past the first obstacle (at 0.3 m) with the
#: pelvis 0.2 m beyond it; 0.2 m up the slope (which starts at 0.3 m); the walking goal on flat
#: ground.
MIN_DISTANCE = {"obstacle": 0.5, "slope": 0.5, "flat": 1.0}
#: Walking, for a push trial: a mean forward speed of at least this (m/s) over the 2 s before it.
WALK_SPEED = 0.03
#: The push starts uniformly in this window (s): one whole gait cycle of the ZMP walker (two 0.5 s
#: steps), so every gait phase is pushed.
PUSH_WINDOW = (3.0, 4.0)


@dataclasses.dataclass(frozen=True)
class Trial:
    controller: str
    challenge: str  # push | obstacle | slope
    value: float  # force (N), obstacle height (cm) or slope (deg)
    direction: str  # push direction, "" otherwise
    seed: int


def trials_for(
    controller: str, challenges: Sequence[str], n: int, first_seed: int = 0
) -> list[Trial]:
    """Every setting of the paper's challenges, ``n`` seeded trials each (seeds ``first_seed``
    to ``first_seed + n - 1``)."""
    out = []
    for ch in challenges:
        if ch == "push":
            settings = [(f, d) for d in PUSH_DIRECTIONS for f in PUSH_FORCES]
        elif ch == "obstacle":
            settings = [(h, "") for h in OBSTACLE_HEIGHTS_CM]
        elif ch == "slope":
            settings = [(a, "") for a in SLOPES_DEG]
        elif ch == "flat":
            settings = [(0.0, "")]
        else:
            raise ValueError(f"unknown challenge {ch!r}; known: {', '.join(CHALLENGES)}")
        seeds = range(first_seed, first_seed + n)
        out += [Trial(controller, ch, v, d, s) for v, d in settings for s in seeds]
    return out


def _env_kwargs(trial: Trial, rng: np.random.Generator) -> tuple[dict[str, Any], float | None]:
    if trial.challenge == "push":
        t_push = float(rng.uniform(*PUSH_WINDOW))
        force = trial.value * np.array(PUSH_DIRECTIONS[trial.direction], dtype=np.float64)
        return {"pushes": [(t_push, force.tolist(), 0.2)], "duration": 8.0}, t_push
    if trial.challenge == "obstacle":
        xs, x = [], 0.3
        while x < 2.0:
            xs.append(x)
            x += float(rng.uniform(0.2, 0.5))
        return {"obstacles": [(p, trial.value / 100.0) for p in xs], "duration": 10.0}, None
    if trial.challenge == "flat":
        return {"duration": 10.0}, None
    return {"slope_deg": trial.value, "slope_start": 0.3, "duration": 10.0}, None


def trial_env_kwargs(trial: Trial) -> tuple[dict[str, Any], float | None]:
    """The env settings of ``trial`` (push, obstacles, slope, duration) drawn from its seed, and
    the push's start time (None without a push)."""
    code = {"push": 1, "obstacle": 2, "slope": 3, "flat": 4}[trial.challenge]
    return _env_kwargs(trial, np.random.default_rng([trial.seed, code, int(trial.value * 100)]))


def _one_thread() -> None:
    """Worker processes run small networks: one torch thread each avoids oversubscription."""
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(1)


@functools.lru_cache(maxsize=4)
def _load_policy(path: str):
    """A trained agent, loaded once per worker process."""
    from rewdecomp.training.agent import Agent

    return Agent.load(path)


#: The ZMP walkers' names (rewdecomp.control.zmp.WALKERS, docs/zmp.md): the baseline, the
#: first closed loop, the open loop.
ZMP_WALKERS = tuple(WALKERS)
#: The classical controllers: the ZMP walkers and the stand pose.
CLASSICAL = (*ZMP_WALKERS, "stand")


#: Robot options a controller's name may carry after "@" (``zmp@sole_length=1``), the same
#: for every trial of that controller: the scales of the soles' length and width from the
#: 12 x 7 cm reference sole (the env's ``sole_scale``). A name without them runs on the benchmark
#: robot, :data:`~rewdecomp.envs.aida_model.BENCHMARK_SOLE_SCALE` (18 x 7 cm soles).
ROBOT_OPTIONS = ("sole_length", "sole_width")


def parse_controller(spec: str) -> tuple[str, dict[str, float]]:
    """A harness controller name -> (the controller, its robot options):
    ``"zmp@sole_length=1"`` -> ``("zmp", {"sole_length": 1.0})``; options are ``key=number``
    pairs joined by commas, keys from :data:`ROBOT_OPTIONS`."""
    base, _, text = spec.partition("@")
    options: dict[str, float] = {}
    for item in filter(None, text.split(",")):
        key, eq, value = item.partition("=")
        if key not in ROBOT_OPTIONS or not eq:
            raise ValueError(
                f"controller {spec!r}: robot option {item!r} is not key=value with a key in "
                f"{', '.join(ROBOT_OPTIONS)}"
            )
        try:
            options[key] = float(value)
        except ValueError:
            raise ValueError(
                f"controller {spec!r}: {key} must be a number, got {value!r}"
            ) from None
    if not base:
        raise ValueError(f"controller {spec!r} names no controller before '@'")
    return base, options


def sole_scale(options: dict[str, float]) -> tuple[float, float]:
    """The env's ``sole_scale`` (length, width) of :func:`parse_controller`'s options (the
    benchmark robot's where they give none)."""
    length, width = BENCHMARK_SOLE_SCALE
    return options.get("sole_length", length), options.get("sole_width", width)


def robot_suffix(scales: tuple[float, float]) -> str:
    """The "@" options that name the soles ``scales`` where they differ from the benchmark
    robot's: (1, 1) -> ``"@sole_length=1"``, the benchmark's -> ``""``."""
    pairs = zip(ROBOT_OPTIONS, scales, BENCHMARK_SOLE_SCALE)
    text = ",".join(f"{key}={k:g}" for key, k, bench in pairs if k != bench)
    return f"@{text}" if text else ""


def resolve_controller(spec: str) -> str:
    """``spec`` with the robot a policy checkpoint was trained on, where the name gives none
    and it is not the benchmark robot: ``"run/policy.pt"`` trained on 12 x 7 cm soles
    (``sole_scale`` 1) -> ``"run/policy.pt@sole_length=1"``, so that tables and plots say which
    soles its trials ran on. Other names are returned as they are."""
    base, options = parse_controller(spec)
    if base in CLASSICAL or options:
        return spec
    trained = _load_policy(base).config.env_kwargs.get("sole_scale", BENCHMARK_SOLE_SCALE)
    return base + robot_suffix(sole_scales(trained))


def display_name(spec: str) -> str:
    """The controller's name in tables and plots: a checkpoint's file stem, with its robot
    options."""
    base, at, text = spec.partition("@")
    name = base if base in CLASSICAL else Path(base).stem
    return f"{name}{at}{text}"


class Controller:
    """A controller of the harness by name: one of :data:`CLASSICAL`, or a policy checkpoint's
    path, with robot options after "@" (:func:`parse_controller`). ``reset(env)`` at each
    episode start, then ``act(obs, env)`` for each action."""

    def __init__(self, spec: str) -> None:
        self.spec = spec
        self.name, options = parse_controller(spec)
        self.robot = {"sole_scale": sole_scale(options)} if options else {}
        self.agent = None
        if self.name not in CLASSICAL:
            self.agent = _load_policy(self.name)

    def make_env(self, kwargs: dict[str, Any]):
        from rewdecomp.training.agent import build_env

        if self.agent is None:
            return build_env(ENV_ID, {**TRIAL_ENV, **kwargs, **self.robot}, 1)
        cfg = self.agent.config
        env_id = self.agent.env_id if self.agent.env_id.startswith("rewdecomp/Aida") else ENV_ID
        env_kwargs = {**trial_kwargs(cfg.env_kwargs), **TRIAL_ENV, **kwargs, **self.robot}
        return build_env(env_id, env_kwargs, cfg.frame_stack)

    def reset(self, env) -> None:
        if self.name in ZMP_WALKERS:
            self.walker = WALKERS[self.name](sole_scale=env.unwrapped.sole_scale)
            self.walker.reset(env.unwrapped.dt)

    def act(self, obs: np.ndarray, env) -> np.ndarray:
        if self.name in ZMP_WALKERS:
            return self.walker.action(env, obs)
        if self.name == "stand":
            return env.unwrapped.targets_to_action(env.unwrapped.stand)
        return self.agent.predict(obs)


def run_trial(
    trial: Trial,
    controller: Controller | None = None,
    step_hook: Callable[[dict[str, Any]], None] | None = None,
    extra_env: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run one trial: its record, with ``success`` from :func:`trial_success`. ``controller``
    (default: ``Controller(trial.controller)``) may be any object with the
    :class:`Controller` methods, to score a controller of one's own; ``step_hook``, if given,
    sees each step's ``info`` (the reward components, contacts); ``extra_env`` overrides the
    trial env's settings last (e.g. another variant's reward)."""
    return _rollout(trial, extra_env, controller=controller, step_hook=step_hook)


def trial_success(record: dict[str, Any]) -> bool:
    """The paper's success, made measurable, from a trial's record (so that reports can
    recompute it). Every challenge needs no fall and a straight walk without flight phases
    (:func:`rewdecomp.studies.aida.gait_metrics.straight_walk`: the heading within
    ``STRAIGHT_LIMITS["yaw_max_deg"]`` of the start heading and the pelvis within
    ``STRAIGHT_LIMITS["lateral_max_m"]`` of the start line throughout, at most
    ``STRAIGHT_LIMITS["airborne"]`` of the control steps with no foot down); then

    - push: the robot was walking before the push (mean forward speed over the 2 s before it
      >= WALK_SPEED) and walking resumes (mean speed over the last 2 s at least half of that);
    - obstacle: past the first obstacle (pelvis x >= MIN_DISTANCE);
    - slope: walking up the slope (x >= MIN_DISTANCE);
    - flat: at least MIN_DISTANCE walked.
    """
    if record["fell"] or not straight_walk(record):
        return False
    if record["challenge"] == "push":
        before, after = record["speed_before"], record["speed_after"]
        return before >= WALK_SPEED and after >= 0.5 * before
    return record["distance"] >= MIN_DISTANCE[record["challenge"]]


def record_video(
    trial: Trial,
    path: str | os.PathLike[str],
    width: int = 480,
    height: int = 360,
    every: int = 1,
) -> dict[str, Any]:
    """Run ``trial`` with the tracking camera and write every ``every``-th control step's frame
    to ``path`` (.gif or .mp4) in real time; the trial's record, with ``video`` set to the path."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from rewdecomp.training.video import write_video

    frames: list[np.ndarray] = []
    render = {"render_mode": "rgb_array", "width": width, "height": height}
    record = _rollout(trial, render, frames.append)
    fps = 1.0 / (record["dt"] * every)
    record["video"] = str(write_video(frames[::every], path, fps=fps))
    return record


def _rollout(
    trial: Trial,
    extra_env: dict[str, Any] | None = None,
    frame_hook: Callable[[np.ndarray], None] | None = None,
    controller: Controller | None = None,
    step_hook: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    kwargs, t_push = trial_env_kwargs(trial)
    ctrl = controller if controller is not None else Controller(trial.controller)
    env = ctrl.make_env({**kwargs, **(extra_env or {})})
    obs, _ = env.reset(seed=trial.seed)
    ctrl.reset(env)
    dt = env.unwrapped.dt
    trace = GaitTrace(dt)
    trace.add(env)
    xs, fell, t = [], False, 0.0
    if frame_hook is not None:
        frame_hook(env.render())
    while True:
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs, env))
        if frame_hook is not None:
            frame_hook(env.render())
        if step_hook is not None:
            step_hook(info)
        t += dt
        xs.append(info["x_position"])
        trace.add(env, info["contact"])
        if terminated:
            fell = True
            break
        if truncated:
            break
    record = {**dataclasses.asdict(trial), "fell": fell, "time": t, "distance": xs[-1], "dt": dt}
    record.update(trace.metrics())
    if trial.challenge == "push":
        n2 = round(2.0 / dt)
        k = min(round(t_push / dt), len(xs))
        before = (xs[k - 1] - xs[max(k - 1 - n2, 0)]) / 2.0
        after = (xs[-1] - xs[max(len(xs) - 1 - n2, 0)]) / 2.0
        record.update(t_push=t_push, speed_before=before, speed_after=after)
    if trial.challenge == "obstacle":
        record["obstacles_passed"] = sum(x < xs[-1] for x, _ in kwargs["obstacles"])
    record["success"] = trial_success(record)
    env.close()
    return record


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a success rate (95% for z = 1.96)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (controller, challenge, direction, setting), controllers in the order they
    first appear: success rate (:func:`trial_success`, recomputed from the records), its Wilson
    95% interval, and the mean and standard deviation of the distance walked (m). Left and right
    pushes also appear pooled as "sideward", the paper's direction."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in records:
        keys = [r["direction"]] + (["sideward"] if r["direction"] in SIDEWARD else [])
        for d in keys:
            groups.setdefault((r["controller"], r["challenge"], d, r["value"]), []).append(r)
    order = {c: i for i, c in enumerate(dict.fromkeys(r["controller"] for r in records))}
    rows = []
    for (c, ch, d, v), group in sorted(groups.items(), key=lambda kv: (order[kv[0][0]], kv[0])):
        s = [trial_success(r) for r in group]
        dist = np.array([r["distance"] for r in group], dtype=np.float64)
        lo, hi = wilson_interval(sum(s), len(s))
        rows.append(
            {
                "controller": c,
                "challenge": ch,
                "direction": d,
                "value": v,
                "trials": len(s),
                "success_rate": sum(s) / len(s),
                "ci_low": lo,
                "ci_high": hi,
                "distance_mean": float(dist.mean()),
                "distance_std": float(dist.std()),
                **_metric_means(group),
            }
        )
    return rows


def _metric_means(group: list[dict[str, Any]]) -> dict[str, float]:
    """``<key>_mean`` of every gait metric
    (:data:`~rewdecomp.studies.aida.gait_metrics.METRIC_KEYS`) over the records of ``group``."""
    return {f"{key}_mean": float(np.mean([r[key] for r in group])) for key in METRIC_KEYS}


def gait_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (controller, challenge), all its settings pooled: trials, falls, successes,
    how many of the trials walked straight (:func:`straight_walk`, fallen or not), and the
    means of the gait metrics (:data:`~rewdecomp.studies.aida.gait_metrics.METRIC_KEYS`)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["controller"], r["challenge"]), []).append(r)
    order = {c: i for i, c in enumerate(dict.fromkeys(r["controller"] for r in records))}
    rows = []
    for (c, ch), group in sorted(
        groups.items(), key=lambda kv: (order[kv[0][0]], CHALLENGES.index(kv[0][1]))
    ):
        rows.append(
            {
                "controller": c,
                "challenge": ch,
                "trials": len(group),
                "falls": sum(bool(r["fell"]) for r in group),
                "successes": sum(trial_success(r) for r in group),
                "straight": sum(straight_walk(r) for r in group),
                "distance_mean": float(np.mean([r["distance"] for r in group])),
                **_metric_means(group),
            }
        )
    return rows


def gait_markdown(records: list[dict[str, Any]]) -> str:
    """:func:`gait_rows` as a Markdown table: how straight, how grounded and how fast each
    controller walked in each challenge."""
    lines = [
        "| controller | challenge | trials | success | falls | straight | x (m) | "
        "max \\|yaw\\| (deg) | max lateral (m) | airborne | cadence (Hz) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in gait_rows(records):
        n = r["trials"]
        lines.append(
            f"| {display_name(r['controller'])} | {r['challenge']} | {n} | "
            f"{r['successes'] / n:.2f} | {r['falls'] / n:.2f} | {r['straight'] / n:.2f} | "
            f"{r['distance_mean']:.2f} | {r['yaw_max_deg_mean']:.1f} | "
            f"{r['lateral_max_m_mean']:.2f} | {100 * r['airborne_mean']:.1f}% | "
            f"{r['cadence_hz_mean']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def run_challenges(
    controllers: Sequence[str],
    challenges: Sequence[str],
    trials: int,
    out: str | os.PathLike[str],
    workers: int | None = None,
    echo: Callable[[str], None] = print,
    first_seed: int = 0,
) -> list[dict[str, Any]]:
    """Run every trial in worker processes; write the report (:func:`write_report`)."""
    controllers = [resolve_controller(c) for c in controllers]
    todo = [t for c in controllers for t in trials_for(c, challenges, trials, first_seed)]
    records = run_trials(todo, workers, echo)
    write_report(records, out)
    return records


def run_trials(
    todo: Sequence[Trial], workers: int | None = None, echo: Callable[[str], None] = print
) -> list[dict[str, Any]]:
    """The records of ``todo``'s trials, run in ``workers`` processes (default: one per core)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    echo(f"{len(todo)} trials on {workers or os.cpu_count()} workers")
    records = []
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_one_thread) as pool:
        for record in pool.map(run_trial, todo, chunksize=4):
            records.append(record)
            if len(records) % max(1, len(todo) // 10) == 0 or len(records) == len(todo):
                echo(f"  {len(records)}/{len(todo)} trials done")
    return records


def write_report(records: list[dict[str, Any]], out: str | os.PathLike[str]) -> list[dict]:
    """trials.json, trials.csv, summary.json, summary.md, comparison.md (and comparison_zmp.md,
    the ZMP walkers alone), gait.md (:func:`gait_markdown`), headline.md
    (:func:`headline_markdown`) and the plots of ``records`` under ``out``; returns the summary
    rows."""
    from rewdecomp.training.checkpoint import write_text_atomic

    out = Path(out)
    rows = summarise(records)
    write_text_atomic(out / "trials.json", json.dumps(records, indent=2))
    write_text_atomic(out / "trials.csv", trials_csv(records))
    write_text_atomic(out / "summary.json", json.dumps(rows, indent=2))
    write_text_atomic(out / "summary.md", summary_markdown(rows))
    write_text_atomic(out / "comparison.md", comparison_markdown(rows))
    write_text_atomic(out / "gait.md", gait_markdown(records))
    write_text_atomic(out / "headline.md", headline_markdown(rows))
    zmp_rows = [r for r in rows if parse_controller(r["controller"])[0] in ZMP_WALKERS]
    if zmp_rows:
        write_text_atomic(out / "comparison_zmp.md", comparison_markdown(zmp_rows))
    if any(parse_controller(r["controller"])[1] for r in rows):
        write_text_atomic(out / "robots.md", robots_markdown(rows))
    write_text_atomic(out / "paper.md", paper_markdown())
    if (out / "README.md").exists():
        refresh_tables(out / "README.md")
    plot_success(rows, out)
    plot_gait(records, out)
    return rows


def trials_csv(records: list[dict[str, Any]]) -> str:
    """Every trial as a CSV row (columns: the union of the records' keys, in first-seen order)."""
    import csv
    import io

    columns = list(dict.fromkeys(k for r in records for k in r))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(records)
    return buf.getvalue()


def read_trials_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a trials.csv (:func:`trials_csv`), typed again; empty cells are dropped."""
    with open(path, newline="") as f:
        return parse_trials_csv(f.read())


def parse_trials_csv(text: str) -> list[dict[str, Any]]:
    """The records of :func:`trials_csv`'s text, typed again; empty cells are dropped."""
    import csv
    import io

    def typed(key: str, value: str) -> Any:
        if key in ("controller", "challenge", "direction"):
            return value
        if value in ("True", "False"):
            return value == "True"
        if key in ("seed", "obstacles_passed"):
            return int(value)
        try:
            return float(value)
        except ValueError:  # a label column another report added (policy, setting, ...)
            return value

    return [
        {k: typed(k, v) for k, v in row.items() if v != "" or k == "direction"}
        for row in csv.DictReader(io.StringIO(text, newline=""))
    ]


def merge_trials(folders: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """The records of several runs of the harness, in order (trials.json, else trials.csv)."""
    records = []
    for folder in folders:
        path = Path(folder) / "trials.json"
        if path.exists():
            records += json.loads(path.read_text())
        elif (Path(folder) / "trials.csv").exists():
            records += read_trials_csv(Path(folder) / "trials.csv")
        else:
            raise FileNotFoundError(f"{path} not found: run aida_benchmark.py --out {folder} first")
    return records


def comparison_markdown(rows: list[dict[str, Any]]) -> str:
    """One line per setting, one column per controller: success rate [95% CI], mean distance
    walked (m; a controller that stands still survives obstacles and slopes without crossing
    them)."""
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    names = [display_name(c) for c in controllers]
    cells: dict[tuple, dict[str, str]] = {}
    for r in rows:
        key = (CHALLENGES.index(r["challenge"]), r["challenge"], r["direction"], r["value"])
        text = (
            f"{r['success_rate']:.2f} [{r['ci_low']:.2f}, {r['ci_high']:.2f}], "
            f"{r['distance_mean']:.2f} m"
        )
        cells.setdefault(key, {})[r["controller"]] = text
    lines = [
        "| challenge | setting | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for (_, ch, d, v), by in sorted(cells.items()):
        setting = "-" if ch == "flat" else f"{d + ' ' if d else ''}{v:g} {UNITS[ch]}"
        lines.append(
            f"| {ch} | {setting} | " + " | ".join(by.get(c, "") for c in controllers) + " |"
        )
    return "\n".join(lines) + "\n"


#: The push directions the paper reports (left and right pooled as sideward).
PAPER_DIRECTIONS = ("forward", "backward", "sideward")
#: The columns of :func:`headline_markdown`: (title, challenge, its (direction, value) settings).
HEADLINE = (
    ("flat: 1 m straight in 10 s", "flat", (("", 0.0),)),
    ("6 N push fwd / bwd / side", "push", tuple((d, 6.0) for d in PAPER_DIRECTIONS)),
    ("10 N push fwd / bwd / side", "push", tuple((d, 10.0) for d in PAPER_DIRECTIONS)),
    ("obstacle 0.6 / 1.4 cm", "obstacle", (("", 0.6), ("", 1.4))),
    ("slope 6 / 12°", "slope", (("", 6.0), ("", 12.0))),
)


def headline_markdown(rows: list[dict[str, Any]]) -> str:
    """A few settings of every challenge, one line per controller: the success rates of
    :func:`summarise`'s rows ("-" where a controller did not run a setting)."""
    rate = {
        (r["controller"], r["challenge"], r["direction"], r["value"]): r["success_rate"]
        for r in rows
    }
    lines = [
        "| controller | " + " | ".join(h[0] for h in HEADLINE) + " |",
        "|---|" + "---|" * len(HEADLINE),
    ]
    for c in dict.fromkeys(r["controller"] for r in rows):
        cells = []
        for _, challenge, settings in HEADLINE:
            parts = [rate.get((c, challenge, d, v)) for d, v in settings]
            cells.append(" / ".join("-" if p is None else f"{p:.2f}" for p in parts))
        lines.append(f"| {display_name(c)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def robots_markdown(rows: list[dict[str, Any]]) -> str:
    """One line per controller and robot (:func:`parse_controller`'s options): the soles (cm),
    the flat-ground success rate, and the push success rates forward / backward / sideward at
    each force, from :func:`summarise`'s rows."""
    rate = {
        (r["controller"], r["challenge"], r["direction"], r["value"]): r["success_rate"]
        for r in rows
    }
    forces = sorted({r["value"] for r in rows if r["challenge"] == "push"})
    lines = [
        "| soles (cm) | controller | flat | "
        + " | ".join(f"{f:g} N fwd / bwd / side" for f in forces)
        + " |",
        "|---|---|---|" + "---|" * len(forces),
    ]
    for c in dict.fromkeys(r["controller"] for r in rows):
        base, options = parse_controller(c)
        length, width = sole_size_cm(sole_scale(options))

        def cell(*key: Any, c: str = c) -> str:
            value = rate.get((c, *key))
            return "-" if value is None else f"{value:.2f}"

        pushes = [" / ".join(cell("push", d, f) for d in PAPER_DIRECTIONS) for f in forces]
        lines.append(
            f"| {length:g} x {width:g} | {display_name(base)} | {cell('flat', '', 0.0)} | "
            + " | ".join(pushes)
            + " |"
        )
    return "\n".join(lines) + "\n"


#: The paper's challenge figures as its text states them (its plots give no numbers; Sec. 5.2).
#: The order of "38%, 38% and 24%" is taken to be the order it lists the directions in.
PAPER_FIGURES: tuple[tuple[str, str, str], ...] = (
    ("push", "6 N, every direction", "all methods, ZMP included: 'good resilience'"),
    ("push", "8 N sideward", "HDPG over 0.90; DDPG and MHDDPG about 0.80"),
    ("push", "10 N forward, backward, sideward", "ZMP 0.38, 0.38, 0.24; the RL methods over 0.50"),
    ("push", "12 and 14 N forward", "HDPG at least about 0.10 above the other methods"),
    (
        "obstacle",
        "0.6 cm",
        "HDPG and MHDDPG 1.00; ZMP 'can hardly walk cross obstacles' (no figure)",
    ),
    ("obstacle", "1.2 cm", "HDPG over 0.60; MHDDPG and DDPG about 0.50"),
    ("obstacle", "1.4 cm", "HDPG about 0.40, the best"),
    ("slope", "12 deg", "HDPG nearly 0.20 above DDPG and MHDDPG"),
)


def paper_markdown() -> str:
    """:data:`PAPER_FIGURES` as a Markdown table."""
    lines = ["| challenge | setting | the paper's figure |", "|---|---|---|"]
    lines += [f"| {c} | {s} | {f} |" for c, s, f in PAPER_FIGURES]
    return "\n".join(lines) + "\n"


def readme_with_tables(text: str, folder: str | os.PathLike[str]) -> str:
    """``text`` with every block between ``<!-- table: NAME -->`` and ``<!-- end table -->``
    replaced by the file ``folder/NAME``: docs include the generated tables, never copies."""
    import re

    def fill(m: re.Match) -> str:
        body = (Path(folder) / m.group(1)).read_text()
        return f"<!-- table: {m.group(1)} -->\n{body}<!-- end table -->"

    return re.sub(r"<!-- table: (\S+) -->\n.*?<!-- end table -->", fill, text, flags=re.S)


def refresh_tables(path: str | os.PathLike[str]) -> None:
    """Rewrite the Markdown file ``path`` with its generated-table blocks filled from the files
    they name (:func:`readme_with_tables`, paths relative to the file's folder)."""
    from rewdecomp.training.checkpoint import write_text_atomic

    path = Path(path)
    write_text_atomic(path, readme_with_tables(path.read_text(), path.parent))


def summary_markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| controller | challenge | direction | setting | trials | success rate [95% CI] "
        "| distance (m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        setting = f"{r['value']:g} {UNITS[r['challenge']]}" if r["challenge"] != "flat" else "-"
        lines.append(
            f"| {r['controller']} | {r['challenge']} | {r['direction'] or '-'} | "
            f"{setting} | {r['trials']} | "
            f"{r['success_rate']:.2f} [{r['ci_low']:.2f}, {r['ci_high']:.2f}] | "
            f"{r['distance_mean']:.2f} ± {r['distance_std']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def line_styles(n: int) -> list[tuple[str, str, str]]:
    """(colour, marker, line style) of ``n`` plotted controllers, no two alike: the ten tab10
    colours with round markers and solid lines, then again with squares and dashes, and so on."""
    markers, lines = ("o", "s", "^", "D"), ("-", "--", ":", "-.")
    return [
        (f"C{i % 10}", markers[i // 10 % len(markers)], lines[i // 10 % len(lines)])
        for i in range(n)
    ]


def plot_gait(records: list[dict[str, Any]], out: Path) -> Path | None:
    """``gait_flat.png``: every flat-ground trial as a point, distance walked against the
    largest heading change and against the largest distance from the start line, one colour per
    controller, the straight-walking limits as lines (None without flat trials)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rewdecomp.training.curves import save_figure

    flat = [r for r in records if r["challenge"] == "flat"]
    if not flat:
        return None
    controllers = list(dict.fromkeys(r["controller"] for r in flat))
    styles = dict(zip(controllers, line_styles(len(controllers))))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    panels = (
        ("yaw_max_deg", "largest |heading change| (deg)"),
        ("lateral_max_m", "largest distance from the start line (m)"),
    )
    for ax, (key, label) in zip(axes, panels):
        for c in controllers:
            mine = [r for r in flat if r["controller"] == c]
            colour, marker, _ = styles[c]
            ax.scatter(
                [r[key] for r in mine],
                [r["distance"] for r in mine],
                s=12,
                color=colour,
                marker=marker,
                alpha=0.6,
                label=display_name(c),
            )
        ax.axvline(STRAIGHT_LIMITS[key], color="k", linestyle="--", linewidth=1)
        ax.axhline(MIN_DISTANCE["flat"], color="k", linestyle=":", linewidth=1)
        ax.set_xlabel(label)
        ax.set_ylabel("distance walked in 10 s (m)")
        ax.grid(alpha=0.3)
    axes[0].set_title("flat ground: straight walks lie above and left of the lines", fontsize=9)
    axes[1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return save_figure(fig, out / "gait_flat.png")


def plot_success(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """The paper's figures: success rate against force per push direction, against obstacle
    height, against slope angle; one line per controller, with the Wilson interval as a band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rewdecomp.training.curves import save_figure

    paths = []
    panels = [("push", d) for d in PUSH_DIRECTIONS] + [("obstacle", ""), ("slope", "")]
    xlabel = {"push": "push force (N)", "obstacle": "obstacle height (cm)", "slope": "slope (deg)"}
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    # One style per controller across the figures; each legend lists the figure's own.
    styles = dict(zip(controllers, line_styles(len(controllers))))
    present = {(r["controller"], r["challenge"]) for r in rows}
    for challenge in ("push", "obstacle", "slope"):
        subs = [p for p in panels if p[0] == challenge]
        shown = [c for c in controllers if (c, challenge) in present]
        if not shown:
            continue
        width = 4.0 * len(subs) if len(subs) > 1 else 6.4
        # The legend under the panels, in as many columns as its longest label allows.
        label_w = 0.5 + 0.065 * max(len(display_name(c)) for c in shown)  # inches
        ncol = max(1, min(len(shown), int(width // label_w)))
        legend_h = 0.25 * math.ceil(len(shown) / ncol)
        height = 3.2 + legend_h
        fig, axes = plt.subplots(1, len(subs), figsize=(width, height), squeeze=False)
        for ax, (_, direction) in zip(axes[0], subs):
            for c in shown:
                sel = [
                    r
                    for r in rows
                    if r["controller"] == c
                    and r["challenge"] == challenge
                    and r["direction"] == direction
                ]
                if not sel:
                    continue
                x = [r["value"] for r in sel]
                colour, marker, line = styles[c]
                ax.plot(
                    x,
                    [r["success_rate"] for r in sel],
                    color=colour,
                    marker=marker,
                    linestyle=line,
                    label=display_name(c),
                )
                ax.fill_between(
                    x,
                    [r["ci_low"] for r in sel],
                    [r["ci_high"] for r in sel],
                    color=colour,
                    alpha=0.2,
                )
            ax.set_ylim(-0.05, 1.05)
            ax.set_xlabel(xlabel[challenge])
            ax.set_title(f"{challenge} {direction}".strip())
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel("success rate")
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
        fig.tight_layout(rect=(0, legend_h / height, 1, 1))
        paths.append(save_figure(fig, out / f"success_{challenge}.png", dpi=120))
    return paths

"""A grid of training runs with named budgets, each run resumable and recorded in its own file.

Every run lives in ``OUT/runs/ENV/ALGO/seedS/``: its checkpoint, TensorBoard events and
``metrics.json`` (written by the agent) and ``result.json`` (written when the run ends, done or
failed). Running the same grid again skips runs whose result says done, resumes runs that left
a checkpoint, and retries failed ones.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from rewdecomp.errors import RunFolderInUseError, TrainingStoppedError
from rewdecomp.training.registry import algorithm_names
from rewdecomp.training.stopping import stop_requested, stop_signals

#: The comparison table's algorithms, from the registry (rewdecomp.training.registry).
ALGOS = algorithm_names(table_only=True)
ENVS = {
    "v5": ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"),
    "v4": ("Hopper-v4", "Walker2d-v4", "HalfCheetah-v4"),
}
OFF_POLICY = algorithm_names("off_policy")


@dataclasses.dataclass(frozen=True)
class Budget:
    """How much each run gets: env steps and evaluation cadence per algorithm family."""

    name: str
    off_policy_steps: int
    on_policy_steps: int
    seeds: int
    eval_every: int
    eval_episodes: int
    off_policy_overrides: tuple[str, ...] = ()
    on_policy_overrides: tuple[str, ...] = ()
    description: str = ""

    def steps(self, algo: str) -> int:
        return self.off_policy_steps if algo in OFF_POLICY else self.on_policy_steps

    def overrides(self, algo: str) -> tuple[str, ...]:
        base = (f"eval_every={self.eval_every}", f"eval_episodes={self.eval_episodes}")
        extra = self.off_policy_overrides if algo in OFF_POLICY else self.on_policy_overrides
        return base + extra


BUDGETS = {
    "paper": Budget(
        "paper",
        1_000_000,
        1_000_000,
        10,
        5_000,
        10,
        description="the paper's protocol: 1M env steps, 10 seeds, 10 test episodes every "
        "5,000 steps",
    ),
    "quick": Budget(
        "quick",
        60_000,
        300_000,
        3,
        5_000,
        5,
        off_policy_overrides=("start_steps=10000", "checkpoint_every=20000"),
        description="60k steps (DDPG family) / 300k (PPO family), 3 seeds: a few hours on 2 cores",
    ),
    "medium": Budget(
        "medium",
        300_000,
        300_000,
        3,
        5_000,
        10,
        off_policy_overrides=("checkpoint_every=20000",),
        description="300k steps for every algorithm, 3 seeds, 10 test episodes every 5,000 steps "
        "(the HD-TD3 / HD-SAC comparison of docs/td3_sac.md): about 1 h per off-policy run on "
        "one core",
    ),
    "smoke": Budget(
        "smoke",
        1_500,
        4_096,
        1,
        750,
        2,
        off_policy_overrides=(
            "start_steps=500",
            "batch_size=64",
            "actor_hidden=[64,64]",
            "critic_shared_hidden=[64,64]",
            "buffer_size=10000",
            "checkpoint_every=1000",
        ),
        on_policy_overrides=("steps_per_collect=1024", "repeats=2", "checkpoint_every=2048"),
        description="a few minutes on 2 cores: a check that everything runs, not a result",
    ),
}


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One training run of the grid."""

    algo: str
    env: str
    seed: int
    steps: int
    overrides: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        return f"{self.env}/{self.algo}/seed{self.seed}"

    def folder(self, out: str | os.PathLike[str]) -> Path:
        return Path(out) / "runs" / self.env / self.algo / f"seed{self.seed}"


def make_grid(
    budget: Budget,
    algos: Sequence[str] = ALGOS,
    envs: Sequence[str] = ENVS["v5"],
    seeds: Sequence[int] | None = None,
) -> list[RunSpec]:
    """All (algo, env, seed) runs of ``budget``; seeds default to 0 .. budget.seeds - 1."""
    seeds = list(range(budget.seeds)) if seeds is None else list(seeds)
    return [
        RunSpec(algo, env, seed, budget.steps(algo), budget.overrides(algo))
        for env in envs
        for algo in algos
        for seed in seeds
    ]


RESULT_NAME = "result.json"


def read_result(folder: Path) -> dict[str, Any] | None:
    path = folder / RESULT_NAME
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None


def spec_config(spec: RunSpec) -> Any:
    """The config ``spec`` trains with (its algorithm's defaults, then its overrides); a
    ConfigError names the algorithm when an override does not fit it."""
    from rewdecomp.training.config import ConfigError
    from rewdecomp.training.registry import algorithm_class

    cls = algorithm_class(spec.algo)
    try:
        return cls.Config().with_overrides(spec.overrides).with_algorithm(spec.algo, cls.PRESET)
    except ConfigError as exc:
        raise ConfigError(f"{spec.algo}: {exc}") from None


def settings_conflict(spec: RunSpec, out: str | os.PathLike[str]) -> str:
    """Why ``spec``'s folder holds another run ("" when it holds none, or this one): the
    algorithm, seed or settings recorded in its ``config.json`` differ from the spec's."""
    from rewdecomp.training.loading import settings_differences

    path = spec.folder(out) / "config.json"
    if not path.is_file():
        return ""
    try:
        saved = json.loads(path.read_text())
    except json.JSONDecodeError:
        return f"{path} is not valid JSON"
    wanted = spec_config(spec).to_dict()
    parts = []
    if saved.get("algo") != spec.algo or saved.get("seed") != spec.seed:
        parts.append(f"run {saved.get('algo')} seed {saved.get('seed')}")
    differs = settings_differences(saved.get("config", {}), wanted)
    if differs:
        parts.append(f"settings (saved, asked) {differs}")
    return ", ".join(parts)


def check_specs(specs: Sequence[RunSpec], out: str | os.PathLike[str]) -> None:
    """Refuse, before anything trains, overrides that do not fit an algorithm and run folders
    that hold runs with other settings (whose checkpoints and results would be lost)."""
    from rewdecomp.training.config import ConfigError

    for key in {(s.algo, s.overrides): s for s in specs}.values():
        spec_config(key)
    conflicts = [(s, why) for s in specs if (why := settings_conflict(s, out))]
    if conflicts:
        shown = "; ".join(f"{s.key}: {why}" for s, why in conflicts[:3])
        more = f" (and {len(conflicts) - 3} more)" if len(conflicts) > 3 else ""
        raise ConfigError(
            f"{out} holds {len(conflicts)} run(s) with other settings than asked: {shown}{more}; "
            "use another output folder, or the settings those runs were started with"
        )


def is_done(spec: RunSpec, out: str | os.PathLike[str]) -> bool:
    result = read_result(spec.folder(out))
    return bool(
        result and result.get("status") == "done" and result.get("num_steps", 0) >= spec.steps
    )


def run_one(spec: RunSpec, out: str, threads: int = 1) -> dict[str, Any]:
    """Train one run (resuming its checkpoint if there is one) and return its result record.
    Never raises: a failure is returned (and recorded) with its error and traceback."""
    import torch

    torch.set_num_threads(threads)
    folder = spec.folder(out)
    try:
        with claimed([folder]):
            return _run_one(spec, out, folder)
    except RunFolderInUseError as exc:  # nothing is written into a folder another one uses
        return {**_failed(spec, str(exc)), "in_use": True}


def _run_one(spec: RunSpec, out: str, folder: Path) -> dict[str, Any]:
    from rewdecomp.training.agent import CHECKPOINT_NAME, algorithm_class

    started = time.time()
    record = _record(spec)
    try:
        cls = algorithm_class(spec.algo)
        ckpt = folder / CHECKPOINT_NAME
        if ckpt.exists():
            agent = cls.load(ckpt, logdir=folder)
            record["resumed_from_step"] = agent.num_steps
        else:
            config = cls.Config().with_overrides(spec.overrides)
            agent = cls(spec.env, config, seed=spec.seed, logdir=folder)
        if agent.num_steps < spec.steps:  # else it finished before its result was written
            agent.learn(spec.steps, progress=False)
        record.update(status="done", **agent.metrics())
    except TrainingStoppedError as exc:
        record.update(status="stopped", stopped_at_step=exc.step, error=str(exc))
    except Exception as exc:
        record.update(
            status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc()
        )
    record["session_seconds"] = time.time() - started
    write_result(folder, record)
    return record


def batch_groups(specs: Sequence[RunSpec], size: int) -> list[list[RunSpec]]:
    """Runs that can train as one stacked network (rewdecomp.algos.batched, batched_ppo): the
    runs of one (algo, env, steps, overrides), ``size`` seeds at a time, for every family that
    batches (``seed_batch``); every other run alone."""
    from rewdecomp.training.registry import algorithm_class

    groups: dict[tuple, list[RunSpec]] = {}
    alone: list[list[RunSpec]] = []
    for spec in specs:
        if size > 1 and getattr(algorithm_class(spec.algo), "seed_batch", False):
            groups.setdefault((spec.algo, spec.env, spec.steps, spec.overrides), []).append(spec)
        else:
            alone.append([spec])
    chunks = [g[i : i + size] for g in groups.values() for i in range(0, len(g), size)]
    return chunks + alone


#: Set in a local pool's worker process (:func:`_worker_start`): once a signal has stopped a run
#: there (:func:`stop_requested` keeps it until the next run starts), the groups the pool had
#: already handed that worker are left to do.
_IN_POOL_WORKER = False


def run_group(specs: Sequence[RunSpec], out: str, threads: int = 1) -> list[dict[str, Any]]:
    """Train ``specs`` (one :func:`batch_groups` group) as one SeedBatch, resuming when every run
    has a checkpoint at the same step; a group that cannot batch (one run, or runs resumed at
    different steps) runs one by one. Never raises, like :func:`run_one`. In a pool worker
    whose run has stopped on a signal it starts nothing and returns no record (the group stays
    to do, as one the pool had not handed out yet)."""
    import torch

    if _IN_POOL_WORKER and stop_requested() is not None:
        return []
    if len(specs) == 1:
        return [run_one(specs[0], out, threads)]
    torch.set_num_threads(threads)
    folders = [s.folder(out) for s in specs]
    try:
        with claimed(folders):
            return _run_group(specs, out, threads, folders)
    except RunFolderInUseError as exc:
        return [
            {**_failed(s, f"its seed batch cannot start: {exc}"), "in_use": True} for s in specs
        ]


def _run_group(
    specs: Sequence[RunSpec], out: str, threads: int, folders: list[Path]
) -> list[dict[str, Any]]:
    from rewdecomp.algos.batched import batch_class
    from rewdecomp.algos.batched_ppo import PPOSeedBatch
    from rewdecomp.algos.on_policy import OnPolicyAgent
    from rewdecomp.training.agent import CHECKPOINT_NAME
    from rewdecomp.training.config import ConfigError
    from rewdecomp.training.registry import algorithm_class

    have = [(f / CHECKPOINT_NAME).exists() for f in folders]
    started = time.time()
    records = [_record(s) for s in specs]
    cls = algorithm_class(specs[0].algo)
    batch_cls = PPOSeedBatch if issubclass(cls, OnPolicyAgent) else batch_class(cls)
    try:
        if all(have):
            batch = batch_cls.resume(folders)
            for r, a in zip(records, batch.agents):
                r["resumed_from_step"] = a.num_steps
        elif not any(have):
            config = cls.Config().with_overrides(specs[0].overrides)
            agents = []
            for s, f in zip(specs, folders):
                f.mkdir(parents=True, exist_ok=True)
                agents.append(cls(s.env, config, seed=s.seed, logdir=f))
            batch = batch_cls(agents)
        else:
            raise ConfigError("only some runs of the group have checkpoints")
    except ConfigError as exc:
        alone = [run_one(s, out, threads) for s in specs]
        for r, f in zip(alone, folders):
            r["unbatched"] = f"trained one by one: {exc}"
            write_result(f, r)
        return alone
    try:
        if batch.agents[0].num_steps < specs[0].steps:
            batch.learn(specs[0].steps, progress=False)
        for r, a in zip(records, batch.agents):
            r.update(status="done", batch_seeds=[b.seed for b in batch.agents], **a.metrics())
    except TrainingStoppedError as exc:
        for r in records:
            r.update(status="stopped", stopped_at_step=exc.step, error=str(exc))
    except Exception as exc:
        for r in records:
            r.update(
                status="failed",
                error=f"{type(exc).__name__}: {exc}",
                traceback=traceback.format_exc(),
            )
    for r, f in zip(records, folders):
        r["session_seconds"] = time.time() - started
        write_result(f, r)
    return records


@contextlib.contextmanager
def claimed(folders: Sequence[Path]) -> Iterator[None]:
    """Hold every run folder of ``folders`` for this process (RunFolderInUseError if a live
    process holds one; none is kept then)."""
    from rewdecomp.training.run_lock import claim, release

    held: list[Path] = []
    try:
        for folder in folders:
            claim(folder)
            held.append(folder)
        yield
    finally:
        for folder in held:
            release(folder)


def _record(spec: RunSpec) -> dict[str, Any]:
    return {**dataclasses.asdict(spec), "key": spec.key}


def _failed(spec: RunSpec, error: str) -> dict[str, Any]:
    return {**_record(spec), "status": "failed", "error": error}


def write_result(folder: Path, record: dict[str, Any]) -> None:
    from rewdecomp.training.checkpoint import write_text_atomic

    write_text_atomic(folder / RESULT_NAME, json.dumps(record, indent=2, default=str))


def recorded_steps(folder: Path) -> int:
    """The env steps a run folder records so far (its metrics.json, rewritten at every
    checkpoint); 0 before the first one."""
    try:
        return int(json.loads((folder / "metrics.json").read_text())["num_steps"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0


class Progress:
    """Runs done / running / failed and the estimated time left, on one terminal line; and,
    between runs, the env steps the run folders record (:meth:`steps_line`)."""

    #: The steps line's time left comes from the rate over about this many seconds, so that the
    #: fast random-action start of off-policy runs stops counting once it is past.
    RATE_WINDOW_S = 1800.0

    def __init__(
        self,
        total: int,
        skipped: int,
        workers: int,
        echo: Callable[[str], None],
        todo: Sequence[RunSpec] = (),
        out: str = "",
        clock: Callable[[], float] = time.time,
    ):
        self.total, self.skipped, self.workers, self.echo = total, skipped, workers, echo
        self.done = self.failed = self.stopped = 0
        self.clock = clock
        self.start = clock()
        self.folders = {s.key: (s.folder(out), s.steps) for s in todo}
        self.steps = {key: recorded_steps(f) for key, (f, _) in self.folders.items()}
        self.samples: deque[tuple[float, int]] = deque([(self.start, sum(self.steps.values()))])

    def recent_rate(self, now: float, have: int) -> float:
        """Env steps per second since the oldest sample within :attr:`RATE_WINDOW_S` of
        ``now`` (the session's start until that long has passed); records ``(now, have)``."""
        self.samples.append((now, have))
        while len(self.samples) > 2 and now - self.samples[1][0] >= self.RATE_WINDOW_S:
            self.samples.popleft()
        then, had = self.samples[0]
        return (have - had) / max(now - then, 1e-9)

    def steps_line(self) -> str:
        """Env steps recorded over the unfinished runs, the runs that moved since the last
        line, and the time left at the rate of the last half hour (:meth:`recent_rate`)."""
        now = {key: recorded_steps(f) for key, (f, _) in self.folders.items()}
        moved = [f"{key} {n:,}" for key, n in now.items() if n > self.steps[key]]
        self.steps = now
        have, want = sum(now.values()), sum(n for _, n in self.folders.values())
        rate = self.recent_rate(self.clock(), have)
        eta = f"{(want - have) / rate / 60:.0f} min" if rate > 0 else "?"
        return (
            f"steps: {have:,} of {want:,} ({100 * have / max(want, 1):.0f}%) at the last "
            f"checkpoints; moving: {', '.join(moved) or 'none since the last line'}; left ~{eta}"
        )

    def line(self) -> str:
        finished = self.done + self.failed + self.stopped
        todo = self.total - self.skipped
        running = min(self.workers, todo - finished)
        elapsed = self.clock() - self.start
        eta = "?"
        if finished:
            left = elapsed / finished * (todo - finished)
            eta = f"{left / 60:.1f} min"
        return (
            f"runs: {self.skipped + self.done}/{self.total} done ({self.skipped} earlier), "
            f"{running} running, {self.failed} failed, elapsed {elapsed / 60:.1f} min, left ~{eta}"
        )

    def finish(self, record: dict[str, Any]) -> None:
        if record["status"] == "done":
            self.done += 1
            what = f"best {record['best_return']:.1f}, final {record['final_return']:.1f}"
        elif record["status"] == "stopped":
            self.stopped += 1
            what = f"stopped at step {record['stopped_at_step']:,} (checkpointed)"
        else:
            self.failed += 1
            what = f"FAILED: {record['error'][:200]}"
        self.echo(f"[{record['key']}] {what}\n  {self.line()}")


def run_grid(
    specs: Iterable[RunSpec],
    out: str | os.PathLike[str],
    workers: int | None = None,
    ray_address: str | None = None,
    echo: Callable[[str], None] = print,
    batch_seeds: int = 1,
    status_every: float | None = 300.0,
) -> list[dict[str, Any]]:
    """Run every unfinished run of ``specs``: in local worker processes (one per core by
    default), or as Ray tasks on the cluster at ``ray_address`` (``"local"`` starts one here).
    ``batch_seeds`` > 1 trains up to that many seeds of a DDPG-, TD3-, SAC- or PPO-family run as one
    stacked network per worker or Ray task (:func:`batch_groups`). Every ``status_every``
    seconds without a finished run (None: never) it echoes the env steps the run folders
    record (:meth:`Progress.steps_line`). Returns the records of the
    runs it ran. Raises ConfigError, before anything trains, for overrides that do not fit an
    algorithm or folders that hold runs with other settings (:func:`check_specs`)."""
    out = str(out)
    specs = list(specs)
    check_specs(specs, out)
    todo = [s for s in specs if not is_done(s, out)]
    workers = workers or os.cpu_count() or 1
    progress = Progress(len(specs), len(specs) - len(todo), workers, echo, todo, out)
    echo(progress.line())
    if not todo:
        return []
    groups = batch_groups(todo, batch_seeds) if batch_seeds > 1 else [[spec] for spec in todo]
    with stop_signals():
        if ray_address is not None:
            records = _run_ray(groups, out, ray_address, workers, progress, status_every)
        else:
            records = _run_local_groups(groups, out, workers, progress, status_every)
        if (signum := stop_requested()) is not None:
            raise GridStoppedError(signum, records)
    return records


class GridStoppedError(TrainingStoppedError):
    """:func:`run_grid` stopped on a signal: every running run wrote a checkpoint first, runs
    not started stay to do, and running the grid again resumes them all."""

    def __init__(self, signum: int, records: list[dict[str, Any]]) -> None:
        super().__init__(signum, 0)
        self.records = records
        stopped = sum(r["status"] == "stopped" for r in records)
        self.args = (
            f"stopped by {self.signal_name}: {stopped} running run(s) checkpointed; the same "
            "command resumes them",
        )


#: How often the runner's wait wakes up to look for a stop signal.
POLL_S = 0.5


def _run_local_groups(
    groups: list[list[RunSpec]],
    out: str,
    workers: int,
    progress: Progress,
    status_every: float | None = None,
) -> list[dict]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    records = []
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_worker_start
    ) as pool:
        futures = {pool.submit(run_group, group, out): group for group in groups}
        pending = set(futures)
        last_line, passed_on = time.monotonic(), False
        while pending:
            finished, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            if (signum := stop_requested()) is not None and not passed_on:
                passed_on = True
                _pass_on(signum, pool, pending)
            if finished:
                last_line = time.monotonic()
            elif status_every is not None and time.monotonic() - last_line >= status_every:
                last_line = time.monotonic()
                progress.echo(progress.steps_line())
            for future in finished:
                if not future.cancelled():
                    records += _local_records(future, futures[future], out, progress)
    return records


def _pass_on(signum: int, pool: Any, pending: set) -> None:
    """Stop the pool's runs cleanly: runs not started are dropped (they stay to do), each
    worker gets the signal and checkpoints its run (its loop takes the duplicate a
    scheduler may also send it as the same request)."""
    import signal

    for future in list(pending):
        if future.cancel():
            pending.discard(future)
    for process in list(getattr(pool, "_processes", {}).values()):
        with contextlib.suppress(ProcessLookupError):
            os.kill(process.pid, signal.Signals(signum))


def _local_records(future: Any, group: list[RunSpec], out: str, progress: Progress) -> list[dict]:
    """The records of a finished local ``future`` running ``group``; failures for each run of
    it if its worker process died."""
    try:
        done = future.result()
    except Exception as exc:  # the worker process itself died
        done = []
        for spec in group:
            record = _failed(spec, f"worker died: {type(exc).__name__}: {exc}")
            write_result(spec.folder(out), record)
            done.append(record)
    for record in done:
        progress.finish(record)
    return done


def _worker_start() -> None:
    """A pool worker: in its own process group, so that a terminal's Ctrl-C reaches the runner
    alone, which passes it on (:func:`_pass_on`), and ending with the runner."""
    global _IN_POOL_WORKER
    _IN_POOL_WORKER = True
    os.setpgrp()
    exit_with_parent()


def exit_with_parent() -> None:
    """Make this worker process end as soon as the process that started it does, however that
    one ends (SIGKILL included): a daemon thread waits on the parent's sentinel, which the
    operating system closes when the parent dies. Checkpoints are written atomically, so an
    exit at any moment leaves the run resumable."""
    import multiprocessing as mp
    import threading
    from multiprocessing.connection import wait

    parent = mp.parent_process()
    if parent is None:
        return

    def watch() -> None:
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _run_ray(
    groups: list[list[RunSpec]],
    out: str,
    address: str,
    workers: int,
    progress: Progress,
    status_every: float | None = None,
) -> list[dict]:
    try:
        import ray
    except ModuleNotFoundError:
        raise RuntimeError("--ray needs Ray: pip install 'rewdecomp[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    remote = ray.remote(num_cpus=1, max_retries=0)(run_group)
    pending = {remote.remote(group, out): group for group in groups}
    records = []
    last_line, passed_on = time.monotonic(), False
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
            if stop_requested() is not None and not passed_on:
                passed_on = True  # a task cancelled while it trains stops like a signalled one
                for ref in pending:
                    ray.cancel(ref)
            if not ready:  # run folders on other machines of the cluster count 0 here
                if status_every is not None and time.monotonic() - last_line >= status_every:
                    last_line = time.monotonic()
                    progress.echo(progress.steps_line())
                continue
            last_line = time.monotonic()
            ref = ready[0]
            group = pending.pop(ref)
            try:
                done = ray.get(ref)
            except Exception as exc:  # the task's worker died, or it was cancelled
                if passed_on and isinstance(exc, ray.exceptions.TaskCancelledError):
                    for spec in group:  # a run that was training recorded its stop itself
                        record = read_result(spec.folder(out))
                        if record and record.get("status") == "stopped":
                            records.append(record)
                            progress.finish(record)
                    continue
                done = [_failed(s, f"ray task failed: {type(exc).__name__}: {exc}") for s in group]
            for spec, record in zip(group, done):
                # The driver writes the record too, so results land here even if the run's own
                # folder lives on another machine of the cluster.
                if not record.get("in_use"):
                    write_result(spec.folder(out), record)
                records.append(record)
                progress.finish(record)
    finally:
        if started_here:
            ray.shutdown()
    return records

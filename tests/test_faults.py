"""What a cluster does to a run: stop signals, a run folder used twice, a full or read-only disk.

Real processes get real signals; the full and read-only disks are small tmpfs mounts (skipped,
with the reason, where this machine does not allow mounting)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import ROOT, kill_once_checkpointed, train_cmd

from rewdecomp.errors import RunFolderInUseError, TrainingStoppedError, WriteError
from rewdecomp.training import run_lock
from rewdecomp.training.checkpoint import load_checkpoint, save_checkpoint, write_text_atomic
from rewdecomp.training.stopping import stop_requested, stop_signals

ENV = {**os.environ, "PYTHONPATH": str(ROOT), "REWDECOMP_QUIET": "1"}
OFF = [
    "actor_hidden=[32,32]",
    "critic_shared_hidden=[32,32]",
    "batch_size=32",
    "buffer_size=5000",
    "start_steps=200",
    "eval_every=500",
    "eval_episodes=1",
    "checkpoint_every=200",
    "weight_period=3",
]
PPO = [
    "num_envs=2",
    "steps_per_collect=128",
    "repeats=2",
    "minibatch_size=64",
    "actor_hidden=[32,32]",
    "critic_hidden=[32,32]",
    "eval_every=512",
    "eval_episodes=1",
    "checkpoint_every=256",
    "weight_period=3",
]


def _wait_for(predicate, timeout: float = 120.0) -> None:
    deadline = time.time() + timeout
    while not predicate():
        if time.time() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.05)


def _steps(folder: Path) -> int:
    """Env steps of the run's last checkpoint (0 before the first)."""
    path = folder / "checkpoint.pt"
    return load_checkpoint(path)["counters"]["num_steps"] if path.exists() else 0


def _same_modules(a: Path, b: Path) -> None:
    sa, sb = load_checkpoint(a), load_checkpoint(b)
    assert sa["counters"]["num_steps"] == sb["counters"]["num_steps"]
    assert sa["counters"]["num_updates"] == sb["counters"]["num_updates"]
    assert sa["counters"]["num_episodes"] == sb["counters"]["num_episodes"]
    assert sa["evaluations"] == sb["evaluations"]
    ma, mb = sa["algo_state"], sb["algo_state"]
    if "modules" in ma:  # the replay learners keep theirs together
        ma, mb = ma["modules"], mb["modules"]
    names = [n for n in ("actor", "critic", "policy", "value") if n in ma]
    assert names
    for name in names:
        for key, tensor in ma[name].items():
            assert torch.equal(tensor, mb[name][key]), (name, key)


# ----------------------------------------------------------------------------- signals
@pytest.mark.heavy
@pytest.mark.parametrize(
    ("algo", "overrides", "steps", "stop_after"),
    [("hdpg", OFF, 1_500, 700), ("hdppo", PPO, 2_048, 768)],
)
@pytest.mark.parametrize(
    "signum", [signal.SIGTERM, pytest.param(signal.SIGINT, marks=pytest.mark.heavy)]
)
def test_a_signal_checkpoints_says_so_and_resume_is_exact(
    tmp_path, algo, overrides, steps, stop_after, signum
):
    """The first SIGTERM or SIGINT: the step finishes, a checkpoint is written, one line says
    where it stopped, the exit status is 128 + signal; --resume then ends exactly where an
    uninterrupted run ends."""
    full, cut = tmp_path / "full", tmp_path / "cut"
    subprocess.run(train_cmd(algo, full, steps, 3, overrides), check=True, env=ENV)
    proc = subprocess.Popen(
        train_cmd(algo, cut, steps, 3, overrides),
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for(lambda: cut.is_dir() and _steps(cut) >= stop_after)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    stopped_at = load_checkpoint(cut / "checkpoint.pt")["counters"]["num_steps"]
    assert stop_after <= stopped_at < steps
    name = signal.Signals(signum).name
    assert err.strip().splitlines()[-1] == (
        f"rewdecomp: stopped by {name} at step {stopped_at:,}; `--resume` continues {cut}"
    )
    assert "Traceback" not in err
    resumed = subprocess.run(
        train_cmd(algo, cut, steps, 3, overrides, resume=True),
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming {cut} at step {stopped_at:,}" in resumed.stderr
    _same_modules(full / "checkpoint.pt", cut / "checkpoint.pt")
    a, b = (json.loads((d / "metrics.json").read_text()) for d in (full, cut))
    assert a["best_return"] == b["best_return"] and a["final_return"] == b["final_return"]


def test_a_second_signal_exits_at_once(tmp_path):
    """After the first signal, a second one (past the duplicate window) ends the process
    without waiting; the earlier checkpoint, if any, stays loadable."""
    code = textwrap.dedent(
        """
        import os, signal, time
        from rewdecomp.training.stopping import stop_signals
        with stop_signals():
            print("ready", flush=True)
            time.sleep(60)
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=ENV, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "ready"
    proc.send_signal(signal.SIGTERM)
    time.sleep(1.5)
    assert proc.poll() is None  # the first one only asks
    started = time.time()
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=10) == 143
    assert time.time() - started < 5


def test_stop_signals_restores_handlers_and_ignores_duplicates():
    before = signal.getsignal(signal.SIGTERM)
    with stop_signals():
        assert signal.getsignal(signal.SIGTERM) is not before
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGINT)  # within the window: the same request
        _wait_for(lambda: stop_requested() is not None, 5)
        assert stop_requested() == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    with stop_signals():
        assert stop_requested() is None  # each run starts afresh


def test_python_api_raises_training_stopped_after_its_checkpoint(tmp_path):
    """In a Python program the signal becomes TrainingStoppedError, raised after the
    checkpoint, and `learn` from the loaded checkpoint continues."""
    from rewdecomp.algos import HDPG
    from rewdecomp.training.agent import Agent

    cfg = HDPG.Config().with_overrides([*OFF])
    agent = HDPG("Hopper-v5", cfg, seed=1, logdir=tmp_path, threads=1)
    original = agent._env_step

    def step(obs, action):
        if agent.num_steps == 450:
            os.kill(os.getpid(), signal.SIGTERM)
        return original(obs, action)

    agent._env_step = step
    with pytest.raises(TrainingStoppedError) as info:
        agent.learn(1_000, progress=False)
    assert info.value.step == 451 and info.value.exit_status == 143
    loaded = Agent.load(tmp_path / "checkpoint.pt", logdir=tmp_path)
    assert loaded.num_steps == 451
    loaded.learn(600, progress=False)
    assert loaded.num_steps == 600
    assert not (tmp_path / run_lock.RUN_LOCK).exists()


@pytest.mark.heavy
def test_a_stopped_batch_and_a_killed_batch_resume_as_the_uninterrupted_batch(tmp_path):
    """--batch-seeds: SIGKILL at a periodic checkpoint, then SIGTERM, then a rerun to the end;
    each seed's final networks equal those of the same batch run without interruption."""
    small = (*OFF, "checkpoint_every=300", "eval_every=600")
    code = textwrap.dedent(
        f"""
        import sys
        from rewdecomp.studies.mujoco_table import RunSpec, run_grid
        from rewdecomp.errors import TrainingStoppedError
        specs = [RunSpec("hdpg", "Hopper-v5", s, 1_800, {small!r}) for s in (0, 1)]
        try:
            run_grid(specs, sys.argv[1], workers=1, batch_seeds=2, echo=lambda _: None)
        except TrainingStoppedError as exc:
            print(exc, file=sys.stderr)
            sys.exit(exc.exit_status)
        """
    )
    full, cut = tmp_path / "full", tmp_path / "cut"
    subprocess.run([sys.executable, "-c", code, str(full)], check=True, env=ENV)
    seed0 = cut / "runs" / "Hopper-v5" / "hdpg" / "seed0"
    seed1 = seed0.with_name("seed1")
    at = kill_once_checkpointed(  # seed 1's checkpoint is written after seed 0's
        [sys.executable, "-c", code, str(cut)], seed1 / "checkpoint.pt", 600, ENV
    )
    assert 600 <= at < 1_800
    assert load_checkpoint(seed1 / "checkpoint.pt")["counters"]["num_steps"] == at
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(cut)],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for(lambda: load_checkpoint(seed0 / "checkpoint.pt")["counters"]["num_steps"] > at)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "stopped by SIGTERM: 2 running run(s) checkpointed" in err
    for folder in (seed0, seed1):
        assert json.loads((folder / "result.json").read_text())["status"] == "stopped"
    subprocess.run([sys.executable, "-c", code, str(cut)], check=True, env=ENV)
    for seed in ("seed0", "seed1"):
        done = full / "runs" / "Hopper-v5" / "hdpg" / seed
        _same_modules(done / "checkpoint.pt", seed0.with_name(seed) / "checkpoint.pt")
        assert json.loads((seed0.with_name(seed) / "result.json").read_text())["status"] == "done"


# ----------------------------------------------------------------------------- one process
def _holder(folder: Path) -> subprocess.Popen:
    code = textwrap.dedent(
        f"""
        import time
        from rewdecomp.training.run_lock import claim
        claim({str(folder)!r})
        print("held", flush=True)
        time.sleep(120)
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=ENV, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "held"
    return proc


@pytest.mark.heavy
def test_a_folder_in_use_is_refused_naming_the_process_and_a_stale_claim_is_taken(tmp_path):
    folder = tmp_path / "run"
    proc = _holder(folder)
    try:
        fresh = subprocess.run(
            train_cmd("ddpg", folder, 400, 0, OFF), env=ENV, capture_output=True, text=True
        )
        resume = subprocess.run(
            train_cmd("ddpg", folder, 400, 0, OFF, resume=True),
            env=ENV,
            capture_output=True,
            text=True,
        )
        for out in (fresh, resume):
            assert out.returncode == 2
            assert f"{folder} is in use by process {proc.pid} on " in out.stderr
            assert len(out.stderr.strip().splitlines()) == 1
        assert sorted(p.name for p in folder.iterdir()) == [run_lock.RUN_LOCK]

        from rewdecomp.algos import DDPG

        agent = DDPG("Hopper-v5", DDPG.Config().with_overrides(OFF), logdir=folder)
        with pytest.raises(RunFolderInUseError, match=f"process {proc.pid}"):
            agent.learn(300, progress=False)
        assert sorted(p.name for p in folder.iterdir()) == [run_lock.RUN_LOCK]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert run_lock.holder(folder) is None  # the kernel dropped the dead process's lock
    done = subprocess.run(
        train_cmd("ddpg", folder, 400, 0, OFF), env=ENV, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert not (folder / run_lock.RUN_LOCK).exists()


@pytest.mark.heavy
def test_two_fresh_runs_on_one_folder_one_trains_and_one_is_refused(tmp_path):
    folder = tmp_path / "run"
    cmds = [train_cmd("ddpg", folder, 1_500, s, OFF) for s in (0, 1)]
    first = subprocess.Popen(cmds[0], env=ENV, stderr=subprocess.PIPE, text=True)
    _wait_for(lambda: run_lock.holder(folder) is not None)
    second = subprocess.run(cmds[1], env=ENV, capture_output=True, text=True)
    # refused by the lock, or (on a loaded machine, once the first has checkpointed) by its run
    refusals = (f"in use by process {first.pid}", f"{folder} already holds a run")
    assert second.returncode == 2 and any(r in second.stderr for r in refusals), second.stderr
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert json.loads((folder / "config.json").read_text())["seed"] == 0
    assert len(list(folder.glob("events.out.tfevents.*"))) == 1


@pytest.mark.heavy
def test_the_table_runner_records_a_folder_in_use(tmp_path):
    from rewdecomp.studies.mujoco_table import RunSpec, run_grid

    spec = RunSpec("ddpg", "Hopper-v5", 0, 300, tuple(OFF))
    proc = _holder(spec.folder(tmp_path))
    try:
        (record,) = run_grid([spec], tmp_path, workers=1, echo=lambda _: None)
    finally:
        proc.kill()
        proc.wait()
    assert record["status"] == "failed"
    assert f"in use by process {proc.pid}" in record["error"]
    (record,) = run_grid([spec], tmp_path, workers=1, echo=lambda _: None)
    assert record["status"] == "done"


@pytest.mark.slow
def test_the_table_runner_on_ray_records_a_folder_in_use(tmp_path):
    pytest.importorskip("ray")
    from rewdecomp.studies.mujoco_table import RunSpec, run_grid

    spec = RunSpec("ddpg", "Hopper-v5", 0, 300, tuple(OFF))
    proc = _holder(spec.folder(tmp_path))
    try:
        (record,) = run_grid([spec], tmp_path, workers=1, ray_address="local", echo=lambda _: None)
    finally:
        proc.kill()
        proc.wait()
    assert record["status"] == "failed"
    assert f"in use by process {proc.pid}" in record["error"]


def test_claims_nest_within_a_process(tmp_path):
    run_lock.claim(tmp_path)
    run_lock.claim(tmp_path)
    run_lock.release(tmp_path)
    assert (tmp_path / run_lock.RUN_LOCK).exists()
    run_lock.release(tmp_path)
    assert not (tmp_path / run_lock.RUN_LOCK).exists()


# ----------------------------------------------------------------------------- writes
@pytest.fixture
def small_disk(tmp_path):
    """A 6 MB tmpfs mounted at tmp_path/disk (unmounted afterwards)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if sys.platform != "linux" or os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root on Linux")
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=6m", "tmpfs", str(disk)], capture_output=True
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.decode().strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def _fill(disk: Path, leave: int) -> None:
    """Fill ``disk`` up to ``leave`` free bytes."""
    free = os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize
    with open(disk / "ballast", "wb") as f:
        f.write(b"\0" * max(free - leave, 0))


@pytest.mark.heavy
def test_a_full_disk_gives_one_line_exit_1_and_keeps_the_checkpoint(small_disk):
    run = small_disk / "run"
    first = subprocess.run(train_cmd("ddpg", run, 400, 0, OFF), env=ENV, capture_output=True)
    assert first.returncode == 0, first.stderr
    before = (run / "checkpoint.pt").read_bytes()
    _fill(small_disk, 64 * 1024)
    out = subprocess.run(
        train_cmd("ddpg", run, 800, 0, OFF, resume=True), env=ENV, capture_output=True, text=True
    )
    assert out.returncode == 1, out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("rewdecomp: error: could not write ")
    assert "No space left on device [ENOSPC]" in last
    assert "Traceback" not in out.stderr
    assert (run / "checkpoint.pt").read_bytes() == before
    assert not [p for p in run.iterdir() if p.name.startswith(".") and p.suffix == ".tmp"]
    (small_disk / "ballast").unlink()
    again = subprocess.run(
        train_cmd("ddpg", run, 800, 0, OFF, resume=True), env=ENV, capture_output=True, text=True
    )
    assert again.returncode == 0, again.stderr
    assert "resuming" in again.stderr and "at step 400" in again.stderr


@pytest.mark.heavy
def test_a_read_only_folder_gives_one_line_exit_1(small_disk):
    run = small_disk / "run"
    first = subprocess.run(train_cmd("ddpg", run, 400, 0, OFF), env=ENV, capture_output=True)
    assert first.returncode == 0, first.stderr
    before = (run / "checkpoint.pt").read_bytes()
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    out = subprocess.run(
        train_cmd("ddpg", run, 800, 0, OFF, resume=True), env=ENV, capture_output=True, text=True
    )
    assert out.returncode == 1, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line == (
        f"rewdecomp: error: could not write {run / run_lock.RUN_LOCK}: Read-only file system"
    )
    assert (run / "checkpoint.pt").read_bytes() == before


def test_write_errors_name_the_file_and_keep_the_old_one(tmp_path, monkeypatch):
    """Without a mount: the OS's own errors, as the writes meet them."""
    path = tmp_path / "c.pt"
    save_checkpoint({"x": np.arange(3)}, path)
    before = path.read_bytes()

    def no_space(fd, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", lambda fd: no_space(fd, b""))
    with pytest.raises(WriteError, match=r"could not write .*c\.pt: No space left on device"):
        save_checkpoint({"x": np.arange(1000)}, path)
    with pytest.raises(WriteError, match="nothing was written there"):
        write_text_atomic(tmp_path / "m.json", "{}")
    monkeypatch.undo()
    write_text_atomic(tmp_path / "m.json", "{}")
    monkeypatch.setattr(os, "fsync", lambda fd: no_space(fd, b""))
    with pytest.raises(WriteError, match=r"m\.json: No space .*the file there is left as it was"):
        write_text_atomic(tmp_path / "m.json", "[]")
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert (tmp_path / "m.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.pt", "m.json"]


# TensorBoard's writer thread meets the missing folder too; the run reports it on its own.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_a_vanished_run_folder_is_named(tmp_path):
    import shutil

    from rewdecomp.algos import DDPG

    cfg = DDPG.Config().with_overrides([*OFF, "checkpoint_every=300"])
    agent = DDPG("Hopper-v5", cfg, logdir=tmp_path / "run", threads=1)
    original = agent._env_step

    def step(obs, action):
        if agent.num_steps == 250:
            shutil.rmtree(tmp_path / "run")
        return original(obs, action)

    agent._env_step = step
    with pytest.raises(WriteError, match=r"the run folder .*run no longer exists"):
        agent.learn(1_000, progress=False)

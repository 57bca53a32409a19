"""Exported policies: parity with the torch policy, the manifest, the bundle runner without
torch, and the loop faults it and training share."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from helpers import ROOT, SMALL_OFF_POLICY, SMALL_PPO

import rewdecomp
from rewdecomp.envs.loop_faults import SENSOR_NOISE, FaultyLoop, LoopFaults, quat_from_rpy

pytest.importorskip("onnxruntime")

from rewdecomp.bundle import BundleController, PolicyBundle
from rewdecomp.export import export_policy

CLONE = ROOT / "examples" / "checkpoints" / "aida_zmp_clone.pt"
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "REWDECOMP_QUIET": "1"}


def _recorded(agent, n: int = 1000) -> np.ndarray:
    """``n`` observations of the agent's own env under its exploration (not a grid)."""
    env = agent.build_env()
    obs, _ = env.reset(seed=7)
    out = []
    rng = np.random.default_rng(0)
    while len(out) < n:
        out.append(obs)
        action = agent.predict(obs) + rng.normal(0, 0.3, agent.act_dim)
        obs, _, terminated, truncated, _ = env.step(np.clip(action, agent.act_low, agent.act_high))
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return np.asarray(out)


def _trained(algo: str, tmp_path):
    from rewdecomp.training.registry import algorithm_class

    cls = algorithm_class(algo)
    if algo.endswith("ppo"):
        config = cls.Config(**{**SMALL_PPO, "obs_norm": True})
        agent = cls("Hopper-v5", config, seed=0).learn(1024, progress=False)
    else:
        config = cls.Config(**{**SMALL_OFF_POLICY, "obs_norm": True})
        agent = cls("Hopper-v5", config, seed=0).learn(400, progress=False)
    return agent, agent.save(tmp_path / f"{algo}.pt")


@pytest.mark.parametrize("algo", ["hdpg", "hdtd3", "hdsac", "hdppo"])
def test_each_family_exports_to_both_formats_within_1e_5(tmp_path, algo):
    agent, ckpt = _trained(algo, tmp_path)
    obs = _recorded(agent)
    want = agent.predict(obs)
    for fmt in ("onnx", "torchscript"):
        manifest = export_policy(ckpt, tmp_path / fmt, fmt)
        bundle = PolicyBundle(manifest.parent)
        got = bundle(obs)
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, atol=1e-5, rtol=0)
        np.testing.assert_allclose(bundle(obs[0]), want[0], atol=1e-5, rtol=0)
    m = json.loads(manifest.read_text())
    assert m["run"]["algo"] == algo and m["run"]["steps"] == agent.num_steps
    assert m["env"]["recipe"]["id"] == "Hopper-v5"
    assert m["observation"]["frames"] == 1 and m["observation"]["frame_size"] == 11
    names = [e["name"] for e in m["observation"]["layout"]]
    assert names[:2] == ["qpos.rootz", "qpos.rooty"] and names[5] == "qvel.rootx"
    assert m["action"]["low"] == [-1.0] * 3 and m["control_hz"] == pytest.approx(125.0)


def test_the_aida_bundle_says_what_goes_in_and_out_and_matches_the_policy(tmp_path):
    from rewdecomp.training.agent import Agent

    manifest = export_policy(CLONE, tmp_path / "b", "onnx")
    m = json.loads(manifest.read_text())
    obs = m["observation"]
    assert obs["frames"] == 3 and obs["frame_size"] == 23 and len(obs["layout"]) == 23
    assert obs["layout"][0] == {
        "name": "joint.left_hip_roll",
        "unit": "rad",
        "quantum": pytest.approx(2 * np.pi / 4096),
    }
    assert [e["name"] for e in obs["layout"][10:14]] == [f"imu.quat.{c}" for c in "wxyz"]
    act = m["action"]
    assert act["joints"][0] == "left_hip_roll" and len(act["stand_pose_rad"]) == 10
    assert act["action_scale_rad"] == 0.7 and m["control_hz"] == 25.0
    assert m["env"]["env_kwargs"]["sole_scale"] == [1.0, 1.0]  # trained on 12 x 7 cm soles
    agent = Agent.load(CLONE)
    x = _recorded(agent, 300)
    np.testing.assert_allclose(PolicyBundle(manifest.parent)(x), agent.predict(x), atol=1e-5)


def test_a_harness_trial_from_the_bundle_is_the_policy_trial(tmp_path):
    """The same trial driven by the torch policy and by its bundle: the same walk."""
    from rewdecomp.studies.aida.challenges import TRIAL_ENV, Controller, Trial, run_trial

    export_policy(CLONE, tmp_path / "b", "onnx")
    trial = Trial(str(CLONE), "flat", 0.0, "", 1234)
    torch_run = run_trial(trial, Controller(str(CLONE)))
    bundle = BundleController(PolicyBundle(tmp_path / "b"), env_overrides=TRIAL_ENV)
    bundle_run = run_trial(trial, bundle)
    assert bundle_run["success"] == torch_run["success"] and not bundle_run["fell"]
    assert bundle_run["distance"] == pytest.approx(torch_run["distance"], abs=1e-3)
    assert len(bundle.latencies) == 250


def test_the_runner_works_without_torch(tmp_path):
    export_policy(CLONE, tmp_path / "b", "onnx")
    code = textwrap.dedent(
        f"""
        import sys
        sys.modules["torch"] = None  # any import of torch fails
        from rewdecomp.bundle import BundleController, PolicyBundle
        from rewdecomp.studies.aida.challenges import TRIAL_ENV, Trial, run_trial
        controller = BundleController(
            PolicyBundle({str(tmp_path / "b")!r}), {{"latency": 1}}, env_overrides=TRIAL_ENV
        )
        record = run_trial(Trial("bundle", "flat", 0.0, "", 3), controller)
        print(record["time"], len(controller.latencies))
        """
    )
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code],
        env=ENV,
        capture_output=True,
        text=True,
        check=True,
    )
    t, n = out.stdout.split()
    assert float(t) > 0 and int(n) >= 1


@pytest.mark.heavy
def test_export_and_run_from_the_command_line(tmp_path):
    _, ckpt = _trained("hdpg", tmp_path)
    cli = [sys.executable, "-W", "ignore", "-m", "rewdecomp.cli"]
    out = subprocess.run(
        [*cli, "export", str(ckpt), "--out", str(tmp_path / "b")],
        env=ENV,
        capture_output=True,
        text=True,
        check=True,
    )
    assert "11 inputs (1 frame(s) of 11), 3 actions at 125 Hz" in out.stdout
    run = subprocess.run(
        [*cli, "run", str(tmp_path / "b"), "--trials", "2", "--json"],
        env=ENV,
        capture_output=True,
        text=True,
        check=True,
    )
    report = json.loads(run.stdout)
    assert len(report["returns"]) == 2 and report["inference"]["n"] > 0
    assert report["inference"]["p99_ms"] < 50
    run = subprocess.run(
        [*cli, "run", str(tmp_path), "--trials", "1"], env=ENV, capture_output=True, text=True
    )
    assert run.returncode == 2 and "holds no manifest.json" in run.stderr


# ----------------------------------------------------------------------------- loop faults
def _aida(**kwargs):
    return rewdecomp.make("rewdecomp/AidaWalk-v2", duration=2.0, **kwargs)


def test_latency_applies_each_action_k_periods_later():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (20, 10))
    late, now = _aida(loop_faults={"latency": 2}), _aida()
    o_late, _ = late.reset(seed=1)
    now.reset(seed=1)
    neutral = now.unwrapped.targets_to_action(now.unwrapped.stand)
    fed = [neutral, neutral, *actions[:-2]]
    for a, b in zip(actions, fed):
        o_late, *_ = late.step(a)
        o_now, *_ = now.step(b)
        np.testing.assert_array_equal(o_late, o_now)


def test_sensor_noise_touches_the_imu_only_and_quaternion_follows_the_angles():
    env = _aida(loop_faults=SENSOR_NOISE)
    clean = _aida()
    noisy, _ = env.reset(seed=4)
    true, _ = clean.reset(seed=4)
    np.testing.assert_array_equal(noisy[:10], true[:10])  # joints
    assert np.all(noisy[14:23] != true[14:23])
    np.testing.assert_allclose(noisy[10:14], quat_from_rpy(*noisy[20:23]), atol=1e-12)
    diffs = []
    for _ in range(40):
        a = env.action_space.sample() * 0
        noisy, *_ = env.step(a)
        true, *_ = clean.step(a)
        diffs.append(noisy[14:17] - true[14:17])
    assert np.std(diffs) == pytest.approx(SENSOR_NOISE["gyro_noise"], rel=0.3)


def test_encoder_quantisation_and_dropped_frames():
    layout = _aida().unwrapped.observation_layout()
    loop = FaultyLoop(LoopFaults(encoder_counts=64, drop_rate=0.5), layout)
    loop.reset(np.zeros(10))
    rng = np.random.default_rng(0)
    frames = [np.full(23, 0.1 * i) for i in range(200)]
    seen = [loop.sense(f, rng) for f in frames]
    q = 2 * np.pi / 64
    assert np.allclose(seen[0][:10] / q, np.round(seen[0][:10] / q))
    repeats = sum(np.array_equal(a, b) for a, b in itertools.pairwise(seen))
    assert 70 < repeats < 130  # about half the frames lost


def test_loop_faults_are_checked_and_snapshots_keep_them():
    from rewdecomp.envs.snapshot import restore_env, snapshot_env

    with pytest.raises(ValueError, match="unknown loop_faults keys"):
        _aida(loop_faults={"lag": 1})
    with pytest.raises(ValueError, match="drop_rate"):
        _aida(loop_faults={"drop_rate": 1.0})
    faults = {"latency": 1, **SENSOR_NOISE, "drop_rate": 0.2}
    a, b = _aida(loop_faults=faults), _aida(loop_faults=faults)
    a.reset(seed=2)
    b.reset(seed=9)
    for _ in range(5):
        a.step(np.full(10, 0.1))
    restore_env(b, snapshot_env(a))
    for _ in range(5):
        oa, *_ = a.step(np.full(10, -0.1))
        ob, *_ = b.step(np.full(10, -0.1))
        np.testing.assert_array_equal(oa, ob)


def test_the_runner_applies_its_own_loop_faults_not_the_training_ones(tmp_path):
    """A policy trained through loop faults (env_kwargs["loop_faults"]) runs through exactly the
    faults the runner is given: none unless asked."""
    manifest = export_policy(CLONE, tmp_path / "b", "onnx")
    m = json.loads(manifest.read_text())
    m["env"]["env_kwargs"]["loop_faults"] = {"latency": 1, **SENSOR_NOISE}
    manifest.write_text(json.dumps(m))
    bundle = PolicyBundle(tmp_path / "b")
    _, kwargs = BundleController(bundle).env_id_and_kwargs({})
    assert "loop_faults" not in kwargs
    _, kwargs = BundleController(bundle, {"latency": 2}).env_id_and_kwargs({})
    assert kwargs["loop_faults"]["latency"] == 2 and kwargs["loop_faults"]["gyro_noise"] == 0


def test_a_loop_faults_setting_reads_the_same_from_every_door():
    from rewdecomp.envs.loop_faults import loop_faults_setting
    from rewdecomp.errors import ConfigError

    deploy = {**LoopFaults(latency=1, **SENSOR_NOISE).to_dict()}
    assert loop_faults_setting("deploy") == deploy
    assert loop_faults_setting('{"latency": 2}') == LoopFaults(latency=2).to_dict()
    assert loop_faults_setting({"drop_rate": 0.1})["drop_rate"] == 0.1
    assert loop_faults_setting(None) is None and loop_faults_setting("null") is None
    for bad, why in [
        ("{latency: 1}", "--loop-faults='{latency: 1}': not JSON"),
        ("[1]", r"expected null or an object .*\(latency, gyro_noise"),
        ('{"lag": 1}', r"unknown loop_faults keys \['lag'\]"),
        ('{"latency": -1}', "latency must be a whole number"),
    ]:
        with pytest.raises(ConfigError, match=why):
            loop_faults_setting(bad, "--loop-faults")

"""Mid-episode snapshots of the AIDA env continue it exactly, so PPO's AIDA checkpoints resume
their episodes (rewdecomp.envs.snapshot, AidaWalkEnv.episode_state)."""

import functools
import json
import os
import subprocess

import numpy as np
import pytest
import torch
from helpers import ROOT, assert_same_next_rollout, kill_once_checkpointed, small_ppo, train_cmd

import rewdecomp
from rewdecomp.algos import HDPPO
from rewdecomp.envs.snapshot import SnapshotUnsupportedError, restore_env, snapshot_env
from rewdecomp.training.checkpoint import load_checkpoint, save_checkpoint

ENV_ID = "rewdecomp/AidaWalk-v1"
#: Every randomised model field, a push across the snapshot and the 3-frame stack, on the
#: 12 x 7 cm robot (where these actions topple it: the snapshot carries a fall too).
KWARGS = {
    "sole_scale": 1.0,
    "com_offset": 0.01,
    "mass_scale": (0.9, 1.1),
    "kp_scale": (0.9, 1.1),
    "friction_range": (0.8, 1.2),
    "pushes": [(1.0, (6.0, 0.0, 0.0), 0.2)],
    "frame_stack": 3,
}


def _play(env, actions):
    out = []
    for a in actions:
        obs, _, terminated, truncated, info = env.step(a)
        out.append((obs, info["reward_vector"], info["contact"], terminated, truncated))
        if terminated or truncated:
            break
    return out


def test_a_restored_aida_episode_continues_bit_for_bit(tmp_path):
    actions = np.random.default_rng(0).uniform(-0.1, 0.1, (70, 10)).astype(np.float32)
    first = rewdecomp.make(ENV_ID, **KWARGS)
    first.reset(seed=3)
    _play(first, actions[:24])  # 0.96 s: the push starts 0.04 s later
    save_checkpoint({"env": snapshot_env(first)}, tmp_path / "snap.pt")
    expected = _play(first, actions[24:])

    second = rewdecomp.make(ENV_ID, **KWARGS)
    second.reset(seed=11)  # another episode: other randomised masses, gains, CoM offset
    restore_env(second, load_checkpoint(tmp_path / "snap.pt")["env"])
    got = _play(second, actions[24:])

    assert len(got) == len(expected) == 30 and got[-1][3]  # it falls at step 54
    assert any(r[0] != 0.0 for _, r, _, _, _ in got)  # and takes steps (gait events) before
    for (o1, r1, c1, t1, u1), (o2, r2, c2, t2, u2) in zip(expected, got):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(c1, c2)
        assert (t1, u1) == (t2, u2)
    unwrapped = first.unwrapped, second.unwrapped
    for field in unwrapped[0].RANDOMISED_FIELDS:
        np.testing.assert_array_equal(
            getattr(unwrapped[0].model, field), getattr(unwrapped[1].model, field)
        )


def test_a_snapshot_of_another_aida_build_is_refused():
    env = rewdecomp.make(ENV_ID, frame_stack=3)
    env.reset(seed=0)
    snap = snapshot_env(env)
    other = rewdecomp.make(ENV_ID, frame_stack=1, com_offset=0.01)
    other.reset(seed=5)
    before = other.unwrapped.model.body_ipos.copy()
    with pytest.raises(SnapshotUnsupportedError, match="holds 3 frames, this env stacks 1"):
        restore_env(other, snap)
    np.testing.assert_array_equal(other.unwrapped.model.body_ipos, before)  # left as it was
    for build in ({"obstacles": [(0.5, 0.01)]}, {"slope_deg": 6.0}, {"sole_scale": 1.5}):
        built = rewdecomp.make(ENV_ID, frame_stack=3, **build)
        built.reset(seed=0)
        with pytest.raises(SnapshotUnsupportedError, match="built otherwise"):
            restore_env(built, snap)
    with pytest.raises(SnapshotUnsupportedError, match="no episode state"):
        restore_env(env, {k: v for k, v in snap.items() if k != "episode"})
    snap["physics"] = snap["physics"][:-1]
    with pytest.raises(SnapshotUnsupportedError, match="taken of another model"):
        restore_env(env, snap)


def test_hdppo_aida_checkpoints_hold_the_episodes_and_resume_them(tmp_path, recwarn):
    cfg = small_ppo(frame_stack=1)
    agent = HDPPO(functools.partial(rewdecomp.make, ENV_ID, com_offset=0.01), cfg, seed=1)
    agent.learn(256, progress=False)
    path = agent.save(tmp_path / "aida.pt")
    assert not [w for w in recwarn if "cannot hold the envs' state" in str(w.message)]
    snaps = load_checkpoint(path)["algo_state"]["envs"]
    assert snaps is not None and all("episode" in s for s in snaps["envs"])
    loaded = HDPPO.load(path, env=functools.partial(rewdecomp.make, ENV_ID, com_offset=0.01))
    loaded._start_envs()
    np.testing.assert_array_equal(loaded._obs, agent._obs)
    assert_same_next_rollout(agent, loaded)


def _aida_cmd(logdir, resume=False):
    overrides = [
        "num_envs=4",
        "steps_per_collect=256",
        "repeats=2",
        "eval_every=1024",
        "eval_episodes=1",
        "checkpoint_every=256",
        "actor_hidden=[32,32]",
        "critic_hidden=[32,32]",
    ]
    return train_cmd("hdppo", logdir, 2_048, 2, overrides, resume, env_id=ENV_ID)


@pytest.mark.heavy
def test_a_killed_hdppo_aida_run_resumes_to_the_uninterrupted_result(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    full, killed = tmp_path / "full", tmp_path / "killed"
    subprocess.run(_aida_cmd(full), check=True, env=env, capture_output=True)
    at = kill_once_checkpointed(_aida_cmd(killed), killed / "checkpoint.pt", 768, env)
    assert 768 <= at < 2_048
    subprocess.run(_aida_cmd(killed, resume=True), check=True, env=env, capture_output=True)
    a = json.loads((full / "metrics.json").read_text())
    b = json.loads((killed / "metrics.json").read_text())
    assert a["evaluations"] == b["evaluations"] and len(a["evaluations"]) >= 2
    pa = load_checkpoint(full / "checkpoint.pt")["algo_state"]["policy"]
    pb = load_checkpoint(killed / "checkpoint.pt")["algo_state"]["policy"]
    for key, tensor in pa.items():
        assert torch.equal(tensor, pb[key]), key

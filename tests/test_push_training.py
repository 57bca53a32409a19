"""Random pushes while training (rewdecomp.envs.push_training, AidaWalkEnv's random_pushes): each
episode draws its own schedule from the env's RNG, the pushes move the robot, snapshots carry
them, and bad settings are refused with what was expected."""

import numpy as np
import pytest

import rewdecomp
from rewdecomp.envs.aida import AidaWalkEnv
from rewdecomp.envs.push_training import PUSH_DIRECTIONS, RandomPushes, random_pushes_setting
from rewdecomp.envs.snapshot import SnapshotUnsupportedError, restore_env, snapshot_env
from rewdecomp.errors import ConfigError
from rewdecomp.studies.aida import challenges


def test_the_drawn_pushes_follow_the_distribution():
    pushes = RandomPushes(count=3, force=(6.0, 14.0), window=(2.0, 8.0), duration=0.2)
    rng = np.random.default_rng(0)
    schedules = [pushes.draw(rng) for _ in range(400)]
    assert all(len(s) == 3 for s in schedules)
    flat = [p for s in schedules for p in s]
    starts = np.array([t for t, _, _ in flat])
    forces = np.array([f for _, f, _ in flat])
    assert starts.min() >= 2.0 and starts.max() <= 8.0 and np.ptp(starts) > 5.0
    assert all(s == sorted(s, key=lambda p: p[0]) for s in schedules)
    magnitudes = np.linalg.norm(forces, axis=1)
    assert magnitudes.min() >= 6.0 and magnitudes.max() <= 14.0 and np.ptp(magnitudes) > 7.0
    assert not forces[:, 2].any()  # horizontal only
    units = {tuple(np.sign(f).astype(int)) for f in forces}
    assert units == set(PUSH_DIRECTIONS.values())  # all four directions drawn
    assert {d for _, _, d in flat} == {0.2}


def test_probability_directions_and_the_harness_share_one_table():
    rng = np.random.default_rng(1)
    half = [RandomPushes(probability=0.5).draw(rng) for _ in range(400)]
    assert 150 < sum(bool(s) for s in half) < 250
    assert RandomPushes(probability=0.0).draw(rng) == []
    only_left = RandomPushes(directions=["left"], count=4).draw(rng)
    assert all(f[1] > 0 and f[0] == 0 for _, f, _ in only_left)
    assert challenges.PUSH_DIRECTIONS is PUSH_DIRECTIONS


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"probability": 1.5}, "probability must be in"),
        ({"count": 0}, "count must be a whole number"),
        ({"force": (14.0, 6.0)}, "force must be"),
        ({"force": 10.0}, "force must be a pair"),
        ({"duration": 0.0}, "duration must be a positive"),
        ({"window": (5.0, 1.0)}, "window must be"),
        ({"directions": ["up"]}, "directions must be a non-empty list"),
        ({"strength": 3}, "unknown random_pushes keys"),
        ("[1, 2]", "expected null or an object"),
        ("{not json", "not JSON"),
    ],
)
def test_bad_settings_are_refused_with_what_was_expected(value, message):
    with pytest.raises(ConfigError, match=message):
        random_pushes_setting(value, "--train-pushes")
    if isinstance(value, dict):
        with pytest.raises(ValueError, match=message):
            AidaWalkEnv(random_pushes=value)


def test_settings_round_trip():
    assert random_pushes_setting(None) is None
    benchmark = random_pushes_setting("benchmark")
    assert RandomPushes.of(benchmark) == RandomPushes()
    text = '{"count": 2, "force": [8, 12], "directions": ["forward", "backward"]}'
    setting = random_pushes_setting(text)
    assert setting["force"] == [8.0, 12.0] and setting["directions"] == ["forward", "backward"]
    assert RandomPushes.of(setting).to_dict() == setting


def test_each_reset_draws_its_schedule_from_the_seed_and_the_pushes_move_the_robot():
    env = AidaWalkEnv(random_pushes={"force": (30.0, 30.0), "window": (0.4, 0.4)})
    env.reset(seed=4)
    first = [(t, f.copy(), d) for t, f, d in env.pushes]
    later = []
    for _ in range(6):
        env.reset()
        later.append(tuple(env.pushes[0][1]))
    env.reset(seed=4)
    assert len(first) == 1 and first[0][0] == pytest.approx(0.4)
    np.testing.assert_array_equal(env.pushes[0][1], first[0][1])  # the seed's schedule again
    assert len(set(later)) > 1  # and each episode its own

    calm = AidaWalkEnv()
    calm.reset(seed=4)
    for _ in range(25):
        env.step(np.zeros(10))
        calm.step(np.zeros(10))
    shift = env.data.xpos[env.pelvis, :2] - calm.data.xpos[calm.pelvis, :2]
    direction = first[0][1][:2] / np.linalg.norm(first[0][1][:2])
    assert float(shift @ direction) > 0.01  # 30 N for 0.2 s moves the pelvis the push's way


def test_fixed_pushes_stay_beside_the_drawn_ones():
    fixed = [(1.0, (5.0, 0.0, 0.0), 0.2)]
    env = AidaWalkEnv(pushes=fixed, random_pushes={"count": 2})
    for seed in range(3):
        env.reset(seed=seed)
        assert len(env.pushes) == 3 and env.pushes[0][0] == 1.0


def _play(env, actions):
    out = []
    for a in actions:
        obs, _, terminated, truncated, info = env.step(a)
        out.append((obs, info["reward_vector"], terminated, truncated))
        if terminated or truncated:
            break
    return out


def test_a_snapshot_carries_the_episode_s_drawn_pushes(tmp_path):
    kwargs = {"random_pushes": {"count": 2, "window": (0.5, 1.5), "force": (12.0, 14.0)}}
    actions = np.random.default_rng(0).uniform(-0.1, 0.1, (60, 10)).astype(np.float32)
    first = rewdecomp.make("rewdecomp/AidaWalk-v3", **kwargs)
    first.reset(seed=3)
    _play(first, actions[:10])  # 0.4 s: before either push
    snap = snapshot_env(first)
    expected = _play(first, actions[10:])

    second = rewdecomp.make("rewdecomp/AidaWalk-v3", **kwargs)
    second.reset(seed=8)  # another episode's pushes
    restore_env(second, snap)
    got = _play(second, actions[10:])
    assert len(got) == len(expected)
    for (o1, r1, t1, u1), (o2, r2, t2, u2) in zip(expected, got):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        assert (t1, u1) == (t2, u2)

    plain = rewdecomp.make("rewdecomp/AidaWalk-v3")
    plain.reset(seed=0)
    with pytest.raises(SnapshotUnsupportedError, match="with random_pushes, this one has none"):
        restore_env(plain, snap)
    with pytest.raises(SnapshotUnsupportedError, match="without random_pushes, this one has them"):
        restore_env(second, snapshot_env(plain))


def test_a_continued_run_may_train_on_under_pushes():
    from rewdecomp.algos.off_policy import ReplayConfig
    from rewdecomp.training.loading import continued_changes, continued_config

    saved = ReplayConfig(env_kwargs={"com_offset": 0.015})
    pushed = continued_config(saved, {"env.random_pushes": "benchmark"})
    assert pushed.env_kwargs == {"com_offset": 0.015, "random_pushes": RandomPushes().to_dict()}
    assert continued_changes(saved, pushed)["env.random_pushes"][0] is None
    with pytest.raises(ConfigError, match=r"env.random_pushes=.*count must be a whole number"):
        continued_config(saved, {"env.random_pushes": '{"count": 0}'})


def test_a_continued_run_takes_each_env_options_preset_word():
    from rewdecomp.algos.off_policy import ReplayConfig
    from rewdecomp.envs.loop_faults import SENSOR_NOISE, LoopFaults
    from rewdecomp.training.loading import continued_config

    saved = ReplayConfig(env_kwargs={})
    faulty = continued_config(saved, {"env.loop_faults": "deploy"})
    assert faulty.env_kwargs["loop_faults"] == LoopFaults(latency=1, **SENSOR_NOISE).to_dict()
    with pytest.raises(ConfigError, match=r"env.loop_faults='benchmark': not JSON"):
        continued_config(saved, {"env.loop_faults": "benchmark"})


def test_the_exported_policy_runner_leaves_the_training_pushes_out():
    from types import SimpleNamespace

    from rewdecomp.bundle import BundleController

    trained = {"com_offset": 0.015, "random_pushes": RandomPushes().to_dict()}
    manifest = {"env": {"recipe": {"id": "rewdecomp/AidaWalk-v3"}, "env_kwargs": trained}}
    runner = BundleController(SimpleNamespace(manifest=manifest))
    env_id, kwargs = runner.env_id_and_kwargs({"pushes": [(3.0, (10.0, 0.0, 0.0), 0.2)]})
    assert env_id == "rewdecomp/AidaWalk-v3"
    assert kwargs == {"com_offset": 0.015, "pushes": [(3.0, (10.0, 0.0, 0.0), 0.2)]}

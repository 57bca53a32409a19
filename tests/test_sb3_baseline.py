"""The Stable-Baselines3 peer runs land in the grid's result format and in its report."""

import json
import tempfile

import pytest
import torch
from helpers import load_example

from rewdecomp.studies.mujoco_table.report import write_report
from rewdecomp.training.checkpoint import load_checkpoint

pytest.importorskip("stable_baselines3")


def test_sb3_runs_are_grid_records_in_the_report(tmp_path, monkeypatch, capsys):
    example = load_example("sb3_baseline")
    args = ["--algos", "td3", "sac", "--seeds", "0", "--steps", "600", "--eval-every", "300"]
    args += ["--eval-episodes", "1", "--out", str(tmp_path)]
    monkeypatch.setattr("sys.argv", ["sb3_baseline.py", *args])
    example.main()
    assert "Hopper-v5/sb3-td3/seed0 step 300 of 600: test return" in capsys.readouterr().out
    for algo in ("td3", "sac"):
        record = json.loads(
            (tmp_path / "runs" / "Hopper-v5" / f"sb3-{algo}" / "seed0" / "result.json").read_text()
        )
        assert record["status"] == "done" and record["num_steps"] == 600
        assert [e["step"] for e in record["evaluations"]] == [300, 600]
        assert set(record["final_components"]) == {"forward", "ctrl", "healthy"}
    table = write_report(tmp_path)["markdown"].read_text()
    assert "| SB3 TD3 |" in table and "| SB3 SAC |" in table


def _final_policy(folder):
    state = load_checkpoint(folder / "sb3_checkpoint.pt")
    return state["sb3"]["policy"], state["sb3"]["buffer"]["observations"]


@pytest.mark.heavy
@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_sb3_run_resumes_exactly_after_a_crash(tmp_path, monkeypatch, algo):
    example = load_example("sb3_baseline")
    run = dict(algo=algo, env_id="Hopper-v5", seed=3, steps=600, eval_every=200, episodes=1)
    run["learning_starts"] = 100  # 500 gradient steps, over many random-action episodes
    whole = example.train(**run, folder=tmp_path / "whole", checkpoint_every=600)

    saves = []
    real_save = example.save_checkpoint

    def crash_on_second_save(state, path):
        saves.append(state["sb3"]["counters"]["num_timesteps"])
        if len(saves) == 2:  # the process dies between the checkpoints at 200 and 400 steps
            raise RuntimeError("killed")
        return real_save(state, path)

    monkeypatch.setattr(example, "save_checkpoint", crash_on_second_save)
    with pytest.raises(RuntimeError, match="killed"):
        example.train(**run, folder=tmp_path / "cut", checkpoint_every=200)
    monkeypatch.setattr(example, "save_checkpoint", real_save)
    resumed = example.train(**run, folder=tmp_path / "cut", checkpoint_every=200)

    assert saves == [200, 400]
    assert resumed["evaluations"] == whole["evaluations"]
    assert resumed["overrides"] == ["learning_starts=100"]
    policy_a, buffer_a = _final_policy(tmp_path / "whole")
    policy_b, buffer_b = _final_policy(tmp_path / "cut")
    assert policy_a.keys() == policy_b.keys()
    for name in policy_a:
        assert torch.equal(policy_a[name], policy_b[name]), name
    assert len(buffer_a) == 600 and torch.equal(buffer_a, buffer_b)


def test_sb3_checkpoint_of_other_settings_is_refused(tmp_path):
    example = load_example("sb3_baseline")
    run = dict(algo="td3", env_id="Hopper-v5", seed=0, steps=200, eval_every=100, episodes=1)
    example.train(**run, folder=tmp_path, checkpoint_every=100)
    run.update(steps=300, eval_every=150)
    with pytest.raises(ValueError, match="eval_every"):
        example.train(**run, folder=tmp_path, checkpoint_every=100)


def test_sb3_runs_leave_no_log_folders_in_the_temp_directory(tmp_path, monkeypatch):
    example = load_example("sb3_baseline")
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    run = dict(algo="sac", env_id="Hopper-v5", seed=0, steps=200, eval_every=100, episodes=1)
    example.train(**run, folder=tmp_path / "run", checkpoint_every=50)  # four learn() calls
    assert sorted(p.name for p in temp.iterdir()) == []

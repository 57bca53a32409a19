"""keep_policies and rewdecomp.studies.aida.selection: a run's policies kept at every evaluation,
and the one chosen on held-out flat-ground trials."""

import json

import pytest
import torch
from helpers import TINY_AIDA, load_example

from rewdecomp.studies.aida.challenges import trials_for
from rewdecomp.studies.aida.selection import CRITERION, SELECTION_SEED, select_policy
from rewdecomp.studies.aida.training_report import selection_table
from rewdecomp.training.agent import policy_snapshots
from rewdecomp.training.checkpoint import load_checkpoint

train_aida = load_example("train_aida")
select_cli = load_example("select_policy")

TINY = [*TINY_AIDA, "--walk-episodes", "0"]


def test_trial_seeds_start_where_asked():
    assert [t.seed for t in trials_for("stand", ["flat"], 3, first_seed=1000)] == [1000, 1001, 1002]


@pytest.mark.heavy
def test_kept_policies_are_chosen_on_held_out_flat_trials(tmp_path, capsys):
    out = tmp_path / "run"
    assert train_aida.main([*TINY, "--out", str(out), "--set", "keep_policies=true"]) == 0
    kept = policy_snapshots(out)
    assert [step for step, _ in kept] == [200, 400]
    for step, path in kept:
        state = load_checkpoint(path)
        assert state["counters"]["num_steps"] == step and state["algo_state"]["buffer"] is None
    final = load_checkpoint(out / "policy.pt")["algo_state"]["modules"]["actor"]
    last = load_checkpoint(kept[-1][1])["algo_state"]["modules"]["actor"]
    assert all(torch.equal(final[k], last[k]) for k in final)

    capsys.readouterr()
    assert select_cli.main([str(out), "--trials", "2", "--workers", "1"]) == 0
    assert "selected: step" in capsys.readouterr().out
    result = json.loads((out / "selection.json").read_text())
    assert result["first_seed"] == SELECTION_SEED and result["trials"] == 2
    assert [r["step"] for r in result["policies"]] == [200, 400]
    best = max(result["policies"], key=lambda r: (r["success_rate"], r["distance_mean"], r["step"]))
    assert result["selected"] == best
    assert (out / "selected.pt").read_bytes() == (out / best["policy"]).read_bytes()

    # a second round: the best one again on 3 fresh trials (seeds 1002-1004), selected by those
    assert (
        select_cli.main(
            [str(out), "--trials", "2", "--workers", "1", "--confirm", "1", "--confirm-trials", "3"]
        )
        == 0
    )
    again = json.loads((out / "selection.json").read_text())
    assert again["confirm"] == {"candidates": 1, "trials": 3, "first_seed": SELECTION_SEED + 2}
    confirmed = [r for r in again["policies"] if "confirm_success_rate" in r]
    assert confirmed == [again["selected"]] and again["selected"]["step"] == best["step"]
    printed = capsys.readouterr().out
    assert "second round" in printed and "first round: the figures of" in printed


def test_selection_needs_kept_policies(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="keep_policies=true"):
        select_policy(tmp_path)
    assert select_cli.main([str(tmp_path)]) == 2
    assert "keep_policies=true" in capsys.readouterr().err


@pytest.mark.heavy
def test_a_resumed_run_may_keep_policies_and_evaluate_more_often(tmp_path, capsys):
    out = tmp_path / "run"
    assert train_aida.main([*TINY, "--out", str(out)]) == 0
    assert policy_snapshots(out) == []
    keep = ["--set", "keep_policies=true", "--eval-every", "100"]
    assert train_aida.main([*TINY, "--out", str(out), "--steps", "600", *keep]) == 0
    assert "resuming" in capsys.readouterr().err
    assert [step for step, _ in policy_snapshots(out)] == [500, 600]
    assert load_checkpoint(out / "checkpoint.pt")["config"]["keep_policies"] is True
    # a setting that changes what is learned is still refused
    other = ["--set", "keep_policies=true", "tau=0.01"]
    assert train_aida.main([*TINY, "--out", str(out), "--steps", "800", *other]) == 2
    assert "tau" in capsys.readouterr().err


def test_selection_table_marks_the_selected_policy(tmp_path):
    run = tmp_path / "v1_hdpg"
    run.mkdir()
    table = [
        {"step": 200_000, "policy": "p", "success_rate": 0.5, "distance_mean": 1.2},
        {"step": 325_000, "policy": "q", "success_rate": 0.8, "distance_mean": 1.6},
    ]
    sel = {"trials": 50, "first_seed": 1000, "selected": table[1], "policies": table}
    (run / "selection.json").write_text(json.dumps(sel))
    text = selection_table([run, tmp_path / "no_selection"])
    old = "| v1_hdpg | 50 (1000-1049); scored by forward distance without a fall, not straight "
    assert old + "walking | 200k: 0.50, **325k: 0.80** | 325k (0.80, 1.60 m) |" in text
    sel["criterion"] = CRITERION  # a selection that counted straight walks
    (run / "selection.json").write_text(json.dumps(sel))
    text = selection_table([run, tmp_path / "no_selection"])
    assert "| v1_hdpg | 50 (1000-1049) | 200k: 0.50, **325k: 0.80** | 325k (0.80, 1.60 m) |" in text
    assert "no run" in selection_table([tmp_path / "no_selection"])
    table[0] |= {"confirm_success_rate": 0.4, "confirm_distance_mean": 1.0}
    table[1] |= {"confirm_success_rate": 0.7, "confirm_distance_mean": 1.5}
    sel |= {"confirm": {"candidates": 2, "trials": 200, "first_seed": 1050}}
    (run / "selection.json").write_text(json.dumps(sel))
    assert (
        "| v1_hdpg | 50 (1000-1049); the best 2: 200 (1050-1249) | 200k: 0.50 / 0.40, "
        "**325k: 0.80 / 0.70** | 325k (0.70, 1.50 m) |" in selection_table([run])
    )


@pytest.mark.parametrize("algo", ["hdpg", pytest.param("hdsac", marks=pytest.mark.heavy), "hdppo"])
def test_evaluations_and_checkpoints_do_not_change_what_is_learned(tmp_path, algo):
    """The settings FREE_ON_RESUME lets a resumed run change: with other values, the same
    parameters after the same steps."""
    from helpers import SMALL_OFF_POLICY, SMALL_PPO, pendulum_env

    from rewdecomp.training.registry import algorithm_class

    cls = algorithm_class(algo)
    small = {**SMALL_OFF_POLICY, "start_steps": 200}
    if algo == "hdppo":
        small = {**SMALL_PPO, "num_envs": 2, "steps_per_collect": 128, "repeats": 1}
    params = []
    for i, free in enumerate(
        [
            {"eval_every": 10**9, "checkpoint_every": 0},
            {"eval_every": 150, "eval_episodes": 2, "checkpoint_every": 100, "keep_policies": True},
        ]
    ):
        config = cls.Config(**{**small, **free})
        agent = cls(pendulum_env, config, seed=3, logdir=tmp_path / str(i))
        agent.learn(700, progress=False)
        actor = agent.policy if algo == "hdppo" else agent.nets.actor
        params.append([p.detach().clone() for p in actor.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*params))


@pytest.mark.heavy
def test_a_later_selection_runs_only_the_policies_it_has_not_measured(tmp_path, capsys):
    out = tmp_path / "run"
    keep = ["--set", "keep_policies=true"]
    assert train_aida.main([*TINY, "--out", str(out), *keep]) == 0
    args = [str(out), "--trials", "2", "--workers", "1", "--confirm", "1", "--confirm-trials", "2"]
    assert select_cli.main(args) == 0
    first = json.loads((out / "selection.json").read_text())
    assert all(len(r["sha256"]) == 64 for r in first["policies"])
    # the run goes on to 600 steps: one more kept policy
    assert train_aida.main([*TINY, "--out", str(out), "--steps", "600", *keep]) == 0
    capsys.readouterr()
    assert select_cli.main(args) == 0
    printed = capsys.readouterr().out
    assert "for 2 of 3 policies" in printed and "\n2 trials on 1 worker" in printed
    later = json.loads((out / "selection.json").read_text())
    for old, new in zip(first["policies"], later["policies"], strict=False):
        assert (old["success_rate"], old["distance_mean"]) == (
            new["success_rate"],
            new["distance_mean"],
        )
    # a policy file that changed is measured again
    kept = out / later["policies"][0]["policy"]
    kept.write_bytes((out / later["policies"][1]["policy"]).read_bytes())
    assert select_cli.main(args) == 0
    assert "for 2 of 3 policies" in capsys.readouterr().out

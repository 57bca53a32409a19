import json
import shutil
from pathlib import Path

import pytest

from rewdecomp.studies.aida import reward_returns
from rewdecomp.studies.aida.challenges import Controller
from rewdecomp.studies.aida.reward_returns import (
    REFERENCES,
    RETURNS_FILE,
    V3_ENV,
    returns_file,
    returns_lines,
    reward_settings,
    trial_return,
    update_returns,
)
from rewdecomp.studies.aida.seed_challenges import comparison_runs

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "aida"
STORED = json.loads((RESULTS / RETURNS_FILE).read_text())


def _same(fresh, stored):
    assert fresh["components"] == pytest.approx(stored["components"])
    flat = {k: v for k, v in fresh.items() if k != "components"}
    assert flat == pytest.approx({k: v for k, v in stored.items() if k != "components"})


@pytest.mark.parametrize("name", ["stand", "zmp-tall"])
def test_stored_reference_returns_are_what_a_rerun_gives(name):
    stored = STORED["entries"][name]["trials"][0]
    _same(trial_return(Controller(name), seed=0), stored)


def test_a_stored_policy_return_is_what_a_rerun_gives():
    run = RESULTS / "training" / "v2_hdpg_s3"
    entry = STORED["entries"][run.name]
    assert entry["sha256"] == reward_returns._sha256(run / "selected.pt")
    fresh = trial_return(Controller(str(run / "selected.pt")), seed=1)
    _same(fresh, entry["trials"][1])


def test_returns_sum_the_components_and_discount_from_the_first_step():
    record = trial_return(Controller("stand"), seed=2, gamma=1.0)
    assert record["discounted"] == pytest.approx(record["return"])
    assert record["return"] == pytest.approx(sum(record["components"].values()))
    assert set(record["components"]) == {"gait", "step", "torque", "height", "orientation", "fall"}
    assert not record["fell"]


def test_update_returns_keeps_unchanged_entries_and_reruns_changed_ones(tmp_path, monkeypatch):
    calls = []

    def fake(spec, trials, reward_env):
        calls.append(spec)
        return [{"seed": s, "return": 1.0, "discounted": 1.0, "fell": False} for s in range(trials)]

    monkeypatch.setattr(reward_returns, "controller_returns", fake)
    run = tmp_path / "v2_hdpg_s9"
    run.mkdir()
    shutil.copy(RESULTS / "training" / "v2_hdpg_s3" / "selected.pt", run / "selected.pt")
    untrained = tmp_path / "v2_ddpg_s9"  # no selected policy yet: left out
    untrained.mkdir()
    path = tmp_path / RETURNS_FILE
    first = update_returns([run, untrained], path, trials=2)
    assert calls == [*REFERENCES, str(run / "selected.pt")]
    assert set(first["entries"]) == {*REFERENCES, run.name}
    assert json.loads(path.read_text()) == first
    calls.clear()
    update_returns([run], path, trials=2)
    assert calls == []
    (run / "selected.pt").write_bytes((run / "selected.pt").read_bytes() + b"\0")
    update_returns([run], path, trials=2)
    assert calls == [str(run / "selected.pt")]
    update_returns([run], path, trials=3)  # another trial count reruns everything
    assert len(calls) == 1 + len(REFERENCES) + 1
    calls.clear()
    other = update_returns([run], path, trials=3, reward_env=V3_ENV)  # so does another reward
    assert len(calls) == len(REFERENCES) + 1 and other["env"] == V3_ENV


def test_returns_lines_show_references_then_learners_in_order(tmp_path):
    def entry(values):
        return {
            "sha256": None,
            "trials": [{"return": v, "discounted": v / 2, "fell": v < 0} for v in values],
        }

    data = {
        "gamma": 0.99,
        "env": "rewdecomp/AidaWalk-v2",
        "entries": {
            "stand": entry([-4.0, -2.0]),
            "a": entry([10.0, 20.0]),
            "b": entry([-10.0, 0.0]),
            "c": entry([2.0, 2.0]),
        },
    }
    path = tmp_path / RETURNS_FILE
    path.write_text(json.dumps(data))
    lines = returns_lines(path, {"a": "hdpg", "b": "hdpg", "c": "ddpg"}, ["ddpg", "hdpg"])
    table = [line for line in lines if line.startswith("| ") and "---" not in line][1:]
    assert table == [
        "| stand | - | -3.0 | -1.5 | 1.00 |",
        "| ddpg | 1 | 2.0 | 1.0 | 0.00 |",
        "| hdpg | 2 | 5.0 ± 14.1 | 2.5 ± 7.1 | 0.25 ± 0.35 |",
    ]
    assert "What the learners' reward (`rewdecomp/AidaWalk-v2`" in lines[1]
    # read for the runs of another variant, v2's reward is not theirs
    other = returns_lines(path, {}, [], learners_env="rewdecomp/AidaWalk-v3")
    assert "What the reward (`rewdecomp/AidaWalk-v2`" in other[1]
    assert returns_lines(tmp_path / "missing.json", {}, []) == []


def _stored_mean(stored, name, key="return"):
    """A returns file's mean of ``key`` over one controller's trials."""
    trials = stored["entries"][name]["trials"]
    return sum(t[key] for t in trials) / len(trials)


def test_the_ordering_docs_aida_states_holds_in_the_stored_returns():
    def mean(name, key="return"):
        return _stored_mean(STORED, name, key)

    assert mean("zmp-tall") > mean("stand") > mean("zmp")
    ddpg_family = [
        n for n in STORED["entries"] if n.startswith(("v2_ddpg_", "v2_mhddpg_", "v2_hdpg_"))
    ]
    assert ddpg_family and all(mean(n) < mean("zmp") for n in ddpg_family)
    hdsac = "v2_hdsac_s2"
    assert mean("stand") < mean(hdsac) < mean("zmp-tall")
    assert mean(hdsac, "discounted") > mean("zmp-tall", "discounted")


def test_update_returns_names_a_file_it_cannot_read(tmp_path):
    path = tmp_path / RETURNS_FILE
    path.write_text("{not json")
    with pytest.raises(ValueError, match="is not a returns file"):
        update_returns([], path)
    assert path.read_text() == "{not json"


def test_v3_ranks_the_straight_walkers_above_every_learned_policy_and_standing():
    """The ordering docs/aida.md states for v3 ("The crouch-tolerant variant"): both closed-loop
    ZMP walkers above standing and above every v2 run's selected policy, undiscounted and
    discounted; standing above every one of those policies undiscounted."""
    stored = json.loads((RESULTS / returns_file(V3_ENV)).read_text())
    assert stored["env"] == V3_ENV

    def mean(name, key="return"):
        return _stored_mean(stored, name, key)

    learned = [n for n in stored["entries"] if n.startswith("v2_")]
    assert len(learned) == len([n for n in STORED["entries"] if n.startswith("v2_")])
    for key in ("return", "discounted"):
        walkers = min(mean("zmp", key), mean("zmp-tall", key))
        assert walkers > mean("stand", key)
        assert all(walkers > mean(n, key) for n in learned)
    assert all(mean("stand") > mean(n) for n in learned)


def test_the_v3_runs_score_below_standing_on_their_own_reward():
    """What docs/aida.md states of the runs trained on v3: each selected policy is in v3's
    returns file and scores below the stand pose there, undiscounted and discounted."""
    stored = json.loads((RESULTS / returns_file(V3_ENV)).read_text())
    runs = [p.name for p in comparison_runs(RESULTS, "v3")]
    assert runs and all(n in stored["entries"] for n in runs)

    for key in ("return", "discounted"):
        stand = _stored_mean(stored, "stand", key)
        assert all(_stored_mean(stored, n, key) < stand for n in runs)


def test_another_variants_reward_reads_the_same_trial():
    """reward_settings swaps the reward only: the same trial walks the same way under v2 and
    v3, and their returns differ by v3's terms alone (a walker without flight: the crouch)."""
    v2 = trial_return(Controller("zmp"), seed=0)
    v3 = trial_return(Controller("zmp"), seed=0, reward_env=V3_ENV)
    assert v3["distance"] == v2["distance"] and v3["fell"] == v2["fell"]
    same = ("gait", "torque", "orientation", "fall")
    assert {k: v3["components"][k] for k in same} == {k: v2["components"][k] for k in same}
    assert v3["components"]["height"] > v2["components"]["height"] + 10
    assert reward_settings("rewdecomp/AidaWalk-v0")["step_reward"] == "distance"
    with pytest.raises(ValueError, match="unknown AIDA reward"):
        reward_settings("Hopper-v5")

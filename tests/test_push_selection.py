"""rewdecomp.studies.aida.push_selection: the flat selection as a gate, then the worst 10 N push
direction on held-out seeds; what the comparison's driver and records make of it."""

import json
from pathlib import Path

import pytest
from helpers import load_example

from rewdecomp.errors import ConfigError
from rewdecomp.studies.aida import push_selection
from rewdecomp.studies.aida.comparison import Protocol, pending_stages, standard_protocol
from rewdecomp.studies.aida.push_selection import (
    PUSH_CRITERION,
    PUSH_SEED,
    PUSH_SELECTED_NAME,
    PUSH_SELECTION_NAME,
    select_robust,
)
from rewdecomp.studies.aida.seed_challenges import comparison_runs
from rewdecomp.studies.aida.selection import CRITERION, SELECTION_SEED, file_digest
from rewdecomp.studies.aida.zmp_start_report import label

keep = load_example("aida_keep_records")
select_cli = load_example("select_policy")

#: step -> (flat rate of the first round, push rates per direction in the first push round,
#: and in the second). 100k walks straight but falls to pushes; 200k recovers in every
#: direction but walks straight in too few flat trials to pass the gate.
FLAT = {100: 1.0, 200: 0.8, 300: 1.0, 400: 0.96}
FIRST = {100: (0.9, 0.1), 200: (1.0, 1.0), 300: (0.6, 0.5), 400: (0.7, 0.4)}
SECOND = {100: (0.9, 0.1), 200: (1.0, 1.0), 300: (0.5, 0.4), 400: (0.8, 0.6)}


def _run(tmp_path: Path) -> Path:
    """A run folder with four kept policies and a finished flat selection (50 + 200 trials)
    whose figures select_policy reuses, so that no trial runs."""
    run = tmp_path / "run"
    (run / "policies").mkdir(parents=True)
    rows = []
    for step, rate in FLAT.items():
        path = run / "policies" / f"step-{step:09d}.pt"
        path.write_bytes(f"policy {step}".encode())
        rows.append(
            {
                "step": step,
                "policy": str(path.relative_to(run)),
                "sha256": file_digest(path),
                "success_rate": rate,
                "distance_mean": 1.1,
            }
        )
    rows[0]["confirm_success_rate"], rows[0]["confirm_distance_mean"] = 1.0, 1.1
    rows[2]["confirm_success_rate"], rows[2]["confirm_distance_mean"] = 0.99, 1.1
    selection = {
        "criterion": CRITERION,
        "trials": 50,
        "first_seed": SELECTION_SEED,
        "confirm": {"candidates": 2, "trials": 200, "first_seed": SELECTION_SEED + 50},
        "selected": rows[0],
        "policies": rows,
    }
    (run / "selection.json").write_text(json.dumps(selection))
    (run / "selected.pt").write_bytes((run / rows[0]["policy"]).read_bytes())
    (run / "config.json").write_text(json.dumps({"algo": "hdpg", "seed": 0}))
    (run / "weights.json").write_text("{}")
    return run


def _fake_trials(monkeypatch):
    calls = []

    def push_rates(policies, trials, first_seed, workers, echo):
        calls.append(("push", sorted(int(Path(p).stem[5:]) for p in policies), first_seed))
        table = FIRST if first_seed == PUSH_SEED else SECOND
        out = {}
        for p in policies:
            worst, rest = table[int(Path(p).stem[5:])]
            out[p] = {"forward": rest, "backward": worst, "left": rest, "right": rest}
        return out

    def flat_rates(policies, trials, first_seed, workers, echo):
        calls.append(("flat", sorted(int(Path(p).stem[5:]) for p in policies), first_seed))
        return {p: (0.95, 1.1) for p in policies}

    monkeypatch.setattr(push_selection, "push_rates", push_rates)
    monkeypatch.setattr(push_selection, "flat_rates", flat_rates)
    return calls


def test_the_gate_then_the_worst_direction_chooses(tmp_path, monkeypatch):
    run, calls = _run(tmp_path), _fake_trials(monkeypatch)
    result = select_robust(run, confirm=2, push_trials=25, confirm_push_trials=50, echo=str)
    # 200k recovers from every push but is not through the flat gate; of the others the
    # two best worst directions (400k 0.4, 300k 0.5) are measured again, and 400k's second
    # figures (worst 0.6) beat 300k's (0.4)
    assert calls == [
        ("push", [100, 300, 400], PUSH_SEED),
        ("push", [300, 400], PUSH_SEED + 25),
        ("flat", [400], SELECTION_SEED + 50),  # 200 flat trials: the flat selection's are 300k's
    ]
    assert result["selected"]["step"] == 400 and result["criterion"] == PUSH_CRITERION
    assert result["selected"]["confirm_push_worst"] == 0.6
    assert result["push"] == {"force": 10.0, "trials": 25, "first_seed": PUSH_SEED}
    assert result["push_confirm"]["first_seed"] == PUSH_SEED + 25
    assert PUSH_SEED >= SELECTION_SEED + 50 + 200  # after the flat rounds' seeds
    assert (run / PUSH_SELECTED_NAME).read_bytes() == b"policy 400"
    assert (run / "selected.pt").read_bytes() == b"policy 100"  # the flat pick stays
    assert json.loads((run / PUSH_SELECTION_NAME).read_text()) == result
    flat_pick = [r for r in result["policies"] if r.get("flat_selected")]
    assert [r["step"] for r in flat_pick] == [100]

    # run again: every push figure is reused, nothing runs
    calls.clear()
    assert (
        select_robust(run, confirm=2, push_trials=25, confirm_push_trials=50, echo=str)["selected"]
        == result["selected"]
    )
    assert calls == []
    # other push trials: measured afresh
    select_robust(run, confirm=2, push_trials=10, confirm_push_trials=50, echo=str)
    assert calls[0] == ("push", [100, 300, 400], PUSH_SEED)


def test_the_push_selection_is_kept_as_the_records_selection(tmp_path, monkeypatch, capsys):
    run = _run(tmp_path)
    with pytest.raises(FileNotFoundError, match="--criterion push first"):
        keep.keep_records(run, tmp_path / "dest", "push")
    _fake_trials(monkeypatch)
    assert select_cli.main([str(run), "--criterion", "push", "--confirm", "2"]) == 0
    assert f"-> {run}/{PUSH_SELECTED_NAME}" in capsys.readouterr().out
    dest = tmp_path / "records" / "zmp_v3_push_hdpg_s0"
    assert keep.main([str(run), str(dest), "--selection", "push"]) == 0
    assert (dest / "selected.pt").read_bytes() == b"policy 400"
    assert json.loads((dest / "selection.json").read_text())["criterion"] == PUSH_CRITERION
    flat = tmp_path / "records" / "zmp_v3_hdpg_s0"
    assert keep.main([str(run), str(flat)]) == 0
    assert (flat / "selected.pt").read_bytes() == b"policy 100"
    # the flat records' label does not take the push selection's folders in
    results = tmp_path
    (results / "training").mkdir()
    for d in (dest, flat):
        d.rename(results / "training" / d.name)
    assert [p.name for p in comparison_runs(results, label("v3"))] == ["zmp_v3_hdpg_s0"]
    assert [p.name for p in comparison_runs(results, label("v3", "push"))] == [dest.name]
    # a push selection replaced by hand is refused
    (run / PUSH_SELECTED_NAME).write_bytes(b"policy 100")
    with pytest.raises(ValueError, match="is not the policy"):
        keep.keep_records(run, dest, "push")


def test_the_push_protocol_selects_from_the_same_run_folders(tmp_path):
    push = standard_protocol("v3", "zmp", "push")
    assert push.is_the_comparisons and push.label == "zmp_v3_push"
    assert push.train_label == "zmp_v3" and push.steps == 300_000
    with pytest.raises(ValueError, match="select must be one of"):
        Protocol(select="best")
    with pytest.raises(ValueError, match="push selection is for the runs from the ZMP walker"):
        Protocol(select="push")
    runs, records = tmp_path / "runs", tmp_path / "records"
    run = runs / "zmp_v3-hdpg-s0"
    run.mkdir(parents=True)
    (run / "metrics.json").write_text(json.dumps({"num_steps": 300_000}))
    (run / "selection.json").write_text("{}")  # the flat selection has run
    stages = pending_stages(push, "hdpg", 0, runs, records)
    assert [s.name for s in stages] == ["select", "keep", "bench"]
    assert stages[0].argv[-4:-2] == ["--criterion", "push"]
    assert stages[1].argv[1:] == [
        str(run),
        str(records / "zmp_v3_push_hdpg_s0"),
        "--selection",
        "push",
    ]
    (run / PUSH_SELECTION_NAME).write_text("{}")
    assert [s.name for s in pending_stages(push, "hdpg", 0, runs, records)] == ["keep", "bench"]
    flat = standard_protocol("v3", "zmp")
    assert [s.name for s in pending_stages(flat, "hdpg", 0, runs, records)] == ["keep", "bench"]


def test_the_driver_takes_the_push_selection_for_the_zmp_start_only(tmp_path, capsys):
    comparison = load_example("aida_comparison")
    base = ["--reward", "v3", "--runs", str(tmp_path / "r"), "--records", str(tmp_path / "rec")]
    base += ["--algos", "hdpg", "--seeds", "1", "--dry-run", "--select", "push"]
    assert comparison.main([*base, "--start", "zmp"]) == 0
    out = capsys.readouterr().out
    assert "--criterion push" in out and "zmp_v3_push_hdpg_s1" in out and "zmp_v3-hdpg-s1" in out
    with pytest.raises(SystemExit):
        comparison.main(base)
    assert "--select push is for the runs started from the ZMP walker" in capsys.readouterr().err


def test_the_sharpness_arm_trains_hdpg_with_sharper_weights_in_its_own_folders(tmp_path, capsys):
    from rewdecomp.studies.aida.comparison import run_folder, train_argv

    train_aida = load_example("train_aida")
    sharp = Protocol(steps=300_000, reward="v3", start="zmp", sharpness=4.0)
    assert sharp.is_the_comparisons
    assert (sharp.train_label, sharp.label) == ("zmp_v3_b4", "zmp_v3_b4")
    assert Protocol(reward="v3", start="zmp", select="push", sharpness=4.0).label == (
        "zmp_v3_b4_push"
    )
    assert run_folder(tmp_path, "hdpg", 0, sharp.train_label).name == "zmp_v3_b4-hdpg-s0"
    argv = train_argv(sharp, "hdpg", 0, Path("r"))
    paper = train_argv(standard_protocol("v3", "zmp"), "hdpg", 0, Path("r"))
    assert set(argv) - set(paper) == {"weight_sharpness=4"}
    config = train_aida.build_config(train_aida.build_parser().parse_args(argv[1:]))
    assert config.weight_sharpness == 4.0  # hdpg: weights "dynamic" by its preset
    with pytest.raises(ValueError, match="needs a learner with dynamic weights"):
        train_argv(sharp, "mhddpg", 0, Path("r"))
    with pytest.raises(ValueError, match="an arm of the ZMP start"):
        Protocol(sharpness=4.0)
    with pytest.raises(ValueError, match="positive number"):
        Protocol(start="zmp", sharpness=0.0)
    comparison = load_example("aida_comparison")
    base = ["--reward", "v3", "--start", "zmp", "--runs", str(tmp_path / "r"), "--dry-run"]
    base += ["--records", str(tmp_path / "rec"), "--seeds", "0", "--sharpness", "4"]
    assert comparison.main([*base, "--algos", "hdpg"]) == 0
    out = capsys.readouterr().out
    assert "weight_sharpness=4" in out and "zmp_v3_b4_hdpg_s0" in out
    with pytest.raises(SystemExit):
        comparison.main([*base, "--algos", "mhddpg"])
    assert "--sharpness is an arm of HDPG from the ZMP walker" in capsys.readouterr().err


def test_the_pushes_arm_trains_under_random_pushes_in_its_own_folders(tmp_path, capsys):
    from rewdecomp.studies.aida.comparison import run_folder, train_argv

    train_aida = load_example("train_aida")
    pushed = Protocol(steps=300_000, reward="v3", start="zmp", train_pushes=True)
    assert pushed.is_the_comparisons
    assert (pushed.train_label, pushed.label) == ("zmp_v3_pt", "zmp_v3_pt")
    both = Protocol(reward="v3", start="zmp", select="push", sharpness=4.0, train_pushes=True)
    assert both.label == "zmp_v3_b4_pt_push"
    assert run_folder(tmp_path, "mhddpg", 2, pushed.train_label).name == "zmp_v3_pt-mhddpg-s2"
    argv = train_argv(pushed, "mhddpg", 0, Path("r"))
    paper = train_argv(standard_protocol("v3", "zmp"), "mhddpg", 0, Path("r"))
    assert [a for a in argv if a not in paper] == ["--train-pushes", "benchmark"]
    config = train_aida.build_config(train_aida.build_parser().parse_args(argv[1:]))
    assert config.env_kwargs["random_pushes"]["force"] == [6.0, 14.0]
    assert (
        "random_pushes"
        not in train_aida.build_config(train_aida.build_parser().parse_args(paper[1:])).env_kwargs
    )
    with pytest.raises(ValueError, match="an arm of the ZMP start"):
        Protocol(train_pushes=True)
    comparison = load_example("aida_comparison")
    base = ["--reward", "v3", "--runs", str(tmp_path / "r"), "--dry-run"]
    base += ["--records", str(tmp_path / "rec"), "--seeds", "0", "--train-pushes"]
    assert comparison.main([*base, "--start", "zmp", "--select", "push", "--algos", "hdpg"]) == 0
    out = capsys.readouterr().out
    assert "--train-pushes benchmark" in out and "zmp_v3_pt_push_hdpg_s0" in out
    assert "zmp_v3_pt-hdpg-s0" in out
    with pytest.raises(SystemExit):
        comparison.main([*base, "--algos", "hdpg"])
    assert "--train-pushes is an arm of the runs from the ZMP walker" in capsys.readouterr().err
    with pytest.raises(
        ConfigError, match=r"--train-pushes=\[1\]: expected null or an object .*, or 'benchmark'"
    ):
        train_aida.build_config(train_aida.build_parser().parse_args(["--train-pushes", "[1]"]))

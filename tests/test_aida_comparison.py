"""examples/aida_comparison.py: the comparison's stages, the committed runs' protocol, and a
quick look end to end."""

import json
from pathlib import Path

import pytest
from helpers import load_example

from rewdecomp.studies.aida.comparison import (
    Protocol,
    pending_stages,
    records_folder,
    run_folder,
    standard_protocol,
    train_argv,
)
from rewdecomp.studies.aida.seed_challenges import SUMMARY_FILE, comparison_runs
from rewdecomp.training.registry import algorithm_class

ROOT = Path(__file__).resolve().parents[1]
train_aida = load_example("train_aida")
comparison = load_example("aida_comparison")


def _names(stages):
    return [s.name for s in stages]


def test_stages_left_for_a_run_at_each_point(tmp_path):
    runs, records = tmp_path / "runs", tmp_path / "records"
    protocol = Protocol()
    assert _names(pending_stages(protocol, "hdpg", 3, runs, records)) == [
        "train",
        "select",
        "keep",
        "bench",
    ]
    run = run_folder(runs, "hdpg", 3)
    run.mkdir(parents=True)
    (run / "metrics.json").write_text(json.dumps({"num_steps": 400_000}))
    assert _names(pending_stages(protocol, "hdpg", 3, runs, records))[0] == "train"
    (run / "metrics.json").write_text(json.dumps({"num_steps": 800_000}))
    assert _names(pending_stages(protocol, "hdpg", 3, runs, records)) == ["select", "keep", "bench"]
    (run / "selection.json").write_text("{}")
    stages = pending_stages(protocol, "hdpg", 3, runs, records)
    assert _names(stages) == ["keep", "bench"]
    dest = records_folder(records, "hdpg", 3)
    assert stages[1].argv[:3] == ["examples/aida_benchmark.py", "--selected", str(dest)]
    dest.mkdir(parents=True)
    (dest / "selected.pt").write_bytes(b"policy")
    assert _names(pending_stages(protocol, "hdpg", 3, runs, records)) == ["keep", "bench"]
    # records kept and the run folder gone (another machine): the challenges only
    other = records_folder(records, "hdpg", 5)
    other.mkdir()
    (other / "selected.pt").write_bytes(b"policy")
    assert _names(pending_stages(protocol, "hdpg", 5, runs, records)) == ["bench"]
    (dest / SUMMARY_FILE).write_text("[]")
    assert pending_stages(protocol, "hdpg", 3, runs, records) == []
    assert Protocol(workers=2).is_the_comparisons and not Protocol(steps=400).is_the_comparisons


@pytest.mark.parametrize("name", ["v2_hdpg_s1", "v2_mhddpg_s2", "v2_ddpg_s0"])
def test_the_train_command_is_the_committed_runs(name):
    """The driver's command builds exactly the config every committed v2 run trained with."""
    folder = ROOT / "docs" / "results" / "aida" / "training" / name
    assert folder in comparison_runs(ROOT / "docs" / "results" / "aida")
    committed = json.loads((folder / "config.json").read_text())
    argv = train_argv(Protocol(), committed["algo"], committed["seed"], Path("runs/x"))
    args = train_aida.build_parser().parse_args(argv[1:])
    assert (args.algo, args.seed, args.steps) == (committed["algo"], committed["seed"], 800_000)
    cls = algorithm_class(committed["algo"])
    config = train_aida.build_config(args).with_algorithm(cls.__name__, cls.PRESET)
    assert config.to_dict() == committed["config"]


def test_sac_runs_leave_out_the_ddpg_exploration_settings():
    argv = train_argv(Protocol(), "hdsac", 0, Path("runs/x"))
    assert "keep_policies=true" in argv
    assert not any(a.startswith(("noise", "target_clip", "actor_lr")) for a in argv)
    config = train_aida.build_config(train_aida.build_parser().parse_args(argv[1:]))
    assert config.keep_policies and config.eval_every == 25_000


def test_a_quick_look_needs_its_own_records_folder(capsys):
    with pytest.raises(SystemExit):
        comparison.main(["--algos", "hdpg", "--seeds", "0", "--steps", "400", "--dry-run"])
    assert "needs its own --records" in capsys.readouterr().err


def test_dry_run_lists_the_commands_and_runs_nothing(tmp_path, capsys):
    argv = ["--algos", "ddpg", "hdsac", "--seeds", "7", "--runs", str(tmp_path / "runs")]
    assert comparison.main([*argv, "--records", str(tmp_path / "rec"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("ddpg seed 7: ") == 4 and out.count("hdsac seed 7: ") == 4
    assert "--set actor_lr=3e-4" in out and not (tmp_path / "runs").exists()


@pytest.mark.heavy
def test_a_quick_look_end_to_end_resumes_and_skips_what_landed(tmp_path, capsys):
    records = tmp_path / "records"
    argv = [
        "--algos", "hdpg", "--seeds", "0", "--runs", str(tmp_path / "runs"),
        "--records", str(records), "--steps", "400", "--every", "200",
        "--select-trials", "1", "--confirm", "0", "--bench-trials", "1", "--challenges", "flat",
        "--train-arg=--start-steps=200", "--train-arg=--eval-episodes=1",
        "--train-arg=--walk-episodes=1", "--train-arg=--duration=2",
    ]  # fmt: skip
    assert comparison.main(argv) == 0
    out = capsys.readouterr().out
    for stage in ("train", "select", "keep", "bench"):
        assert f"hdpg seed 0: {stage} done" in out
    dest = records / "v2_hdpg_s0"
    assert {"config.json", "selected.pt", "selection.json", SUMMARY_FILE} <= {
        p.name for p in dest.iterdir()
    }
    rows = json.loads((dest / SUMMARY_FILE).read_text())
    assert [(r["challenge"], r["trials"]) for r in rows] == [("flat", 1)]
    assert comparison.main(argv) == 0
    assert "hdpg seed 0: landed" in capsys.readouterr().out


def test_the_v3_protocol_trains_on_v3_in_its_own_folders(tmp_path, capsys):
    v3 = Protocol(reward="v3")
    assert v3.is_the_comparisons and v3 != Protocol()
    assert run_folder(tmp_path, "hdsac", 0, "v3").name == "v3-hdsac-s0"
    argv = train_argv(v3, "hdsac", 0, Path("runs/x"))
    args = train_aida.build_parser().parse_args(argv[1:])
    assert args.env == "rewdecomp/AidaWalk-v3"
    v2_argv = train_argv(Protocol(), "hdsac", 0, Path("runs/x"))
    assert [a for a in argv if a not in v2_argv] == ["--env", "rewdecomp/AidaWalk-v3"]
    config, v2_config = (
        train_aida.build_config(train_aida.build_parser().parse_args(a[1:]))
        for a in (argv, v2_argv)
    )
    assert config.to_dict() == v2_config.to_dict()  # the same learner, another reward
    with pytest.raises(ValueError, match="reward must be one of"):
        Protocol(reward="v9")
    argv = ["--reward", "v3", "--algos", "hdpg", "--seeds", "1", "--runs", str(tmp_path / "r")]
    assert comparison.main([*argv, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "--env rewdecomp/AidaWalk-v3" in out and "v3_hdpg_s1" in out


def test_the_zmp_start_trains_from_the_closed_loop_walker_in_its_own_folders(tmp_path, capsys):
    zmp = standard_protocol("v3", start="zmp")
    assert zmp.is_the_comparisons and zmp.label == "zmp_v3" and zmp.steps == 300_000
    assert not Protocol(reward="v3", start="zmp").is_the_comparisons  # 800k is not its budget
    assert run_folder(tmp_path, "hdpg", 0, zmp.label).name == "zmp_v3-hdpg-s0"
    assert records_folder(tmp_path, "hdpg", 0, zmp.label).name == "zmp_v3_hdpg_s0"
    argv = train_argv(zmp, "hdpg", 0, Path("runs/x"))
    args = train_aida.build_parser().parse_args(argv[1:])
    assert (args.demos, args.demo_walker, args.start_steps) == (50_000, "zmp", 0)
    assert (args.action_scale, args.env, args.steps) == (1.3, "rewdecomp/AidaWalk-v3", 300_000)
    config = train_aida.build_config(args)
    scratch = train_aida.build_config(
        train_aida.build_parser().parse_args(
            train_argv(Protocol(reward="v3"), "hdpg", 0, Path("x"))[1:]
        )
    )
    changed = {k for k, v in config.to_dict().items() if v != scratch.to_dict()[k]}
    assert changed == {"bc_weight", "start_steps", "env_kwargs"}  # the stated changes only
    assert config.bc_weight == 10.0 and config.env_kwargs["action_scale"] == 1.3
    with pytest.raises(ValueError, match="deterministic actor"):
        train_argv(zmp, "hdsac", 0, Path("runs/x"))
    with pytest.raises(ValueError, match="start must be one of"):
        Protocol(start="demo")
    base = ["--reward", "v3", "--start", "zmp", "--runs", str(tmp_path / "r"), "--dry-run"]
    base += ["--records", str(tmp_path / "records")]  # not the committed ones: none landed here
    assert comparison.main([*base, "--algos", "hdpg", "--seeds", "2"]) == 0
    out = capsys.readouterr().out
    assert "--demo-walker zmp" in out and "zmp_v3_hdpg_s2" in out and "--steps 300000" in out
    with pytest.raises(SystemExit):
        comparison.main([*base, "--algos", "hdsac"])
    assert "--start zmp needs learners with a deterministic actor" in capsys.readouterr().err

"""The native DDPG-family update equals the Python one to the last bit, and falls back cleanly."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import torch
from helpers import pendulum_env, require_native, small_config

from rewdecomp import native_build
from rewdecomp.algos import DDPG, HDPG, MHDDPG, native
from rewdecomp.algos.ddpg import DDPGAgent
from rewdecomp.studies.aida.challenges import readme_with_tables


@pytest.fixture(scope="module")
def built():
    require_native(native.load, native.failure, "the native update")


def python_path(cls: type[DDPGAgent]) -> type[DDPGAgent]:
    class Python(cls):
        update_path = "lean"

    return Python


def state_tensors(agent: DDPGAgent) -> list[torch.Tensor]:
    nets = [agent.actor, agent.critic, agent.actor_target, agent.critic_target]
    tensors = [p for net in nets for p in net.parameters()]
    for opt in (agent.actor_opt, agent.critic_opt):
        tensors += [t for p in opt.param_groups[0]["params"] for t in opt.state[p].values()]
    return [*tensors, torch.as_tensor(agent.weights), agent.torch_gen.get_state()]


def assert_same(a: DDPGAgent, b: DDPGAgent) -> None:
    assert a.num_updates == b.num_updates > 0
    for p, q in zip(state_tensors(a), state_tensors(b), strict=True):
        assert torch.equal(p, q)
    assert a._last_metrics.keys() == b._last_metrics.keys()
    for key, value in a._last_metrics.items():
        assert torch.equal(value, b._last_metrics[key]), key


@pytest.mark.parametrize(
    ("cls", "overrides"),
    [
        (HDPG, {}),
        (HDPG, {"obs_norm": True, "target_clip": True, "frame_stack": 2}),
        (
            MHDDPG,
            {
                "critic_state_hidden": (16,),
                "critic_action_hidden": (8,),
                "critic_shared_hidden": (24,),
                "obs_norm": True,
                "updates_per_step": 2,
            },
        ),
        (DDPG, {"critic_state_hidden": (16,), "critic_shared_hidden": (24,), "noise": "ou"}),
    ],
    ids=["hdpg", "hdpg-norm-clip", "mhddpg-branched", "ddpg-state-branch"],
)
def test_native_training_equals_the_python_update_bit_for_bit(built, cls, overrides):
    cfg = small_config(start_steps=150, **overrides)
    fast = cls(pendulum_env, cfg, seed=3).learn(450, progress=False)
    ref = python_path(cls)(pendulum_env, cfg, seed=3).learn(450, progress=False)
    assert fast.accelerated.native is not None and ref.accelerated.native is None
    assert_same(fast, ref)


def test_native_update_is_rebuilt_when_a_checkpoint_replaces_the_optimiser_state(built):
    """Train, keep a state, train on, load the state back (new Adam moment tensors; the
    parameters are copied in place) and train again: the same as the Python update doing so."""
    cfg = small_config(start_steps=100, checkpoint_every=0)
    runs = []
    for cls in (HDPG, python_path(HDPG)):
        agent = cls(pendulum_env, cfg, seed=1).learn(250, progress=False, finalize=False)
        saved = copy.deepcopy(agent.state_dict())
        agent.learn(400, progress=False, finalize=False)
        bound = agent.accelerated.native
        agent.load_state_dict(saved)
        if bound is not None:
            assert not bound.current()
        agent.learn(400, progress=False)
        assert agent.accelerated.native is None or agent.accelerated.native is not bound
        runs.append(agent)
    assert_same(*runs)


def test_behaviour_cloning_and_the_switch_keep_the_python_update(built, monkeypatch):
    cfg = small_config(start_steps=40, batch_size=16)
    assert DDPG(pendulum_env, cfg).learn(60, progress=False).accelerated.native is not None
    monkeypatch.setenv("REWDECOMP_NATIVE", "0")
    agent = DDPG(pendulum_env, cfg).learn(60, progress=False)
    assert agent.accelerated.native is None and agent.num_updates > 0


def test_a_failed_build_warns_once_and_training_goes_on(monkeypatch, request):
    def no_compiler(*args, **kwargs):
        raise RuntimeError("Ninja is required to load C++ extensions")

    native_build.forget(native.NAME)
    request.addfinalizer(lambda: native_build.forget(native.NAME))  # the next load is real
    monkeypatch.setattr("torch.utils.cpp_extension.load", no_compiler)
    agent = HDPG(pendulum_env, small_config(start_steps=40, batch_size=16))
    with pytest.warns(RuntimeWarning, match="Ninja is required.*Python update"):
        agent.learn(80, progress=False)
    assert agent.accelerated.native is None and agent.num_updates > 0
    assert "Ninja" in native.failure()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert native.load() is None


def test_docs_quote_the_committed_speed_figures(monkeypatch):
    """docs/aida.md's update-path table is the committed benchmark run's, and the ratios the
    docs quote in prose are that run's."""
    root = Path(__file__).resolve().parents[1]
    monkeypatch.syspath_prepend(str(root / "benchmarks"))
    from aida_update_speed import speed_table

    result = json.loads((root / "docs/results/aida_update_speed_cpu.json").read_text())
    assert result["same_parameters"]
    table = (root / "docs/results/aida_update_speed_cpu.md").read_text()
    assert table == speed_table(result)
    doc = root / "docs/aida.md"
    assert "<!-- table: results/aida_update_speed_cpu.md -->" in doc.read_text()
    assert doc.read_text() == readme_with_tables(doc.read_text(), doc.parent)
    ratios = result["ratios"]
    ratio = ratios["training steps/s, native / before"]
    strict = ratios["training steps/s, native / autograd"]
    update = ratios["update time, autograd / native"]
    rounds = (
        f"{ratios['training steps/s, native / before, lowest round']:.2f}-"
        f"{ratios['training steps/s, native / before, highest round']:.2f}x"
    )
    assert ratio >= 2.0  # the accelerated paths' target: twice the baseline
    assert all(n == result["episodes_ended"]["before"] for n in result["episodes_ended"].values())
    for text in (doc.read_text(), (root / "docs/algorithms.md").read_text()):
        assert all(f"{x:.2f}x" in text for x in (ratio, strict, update))
    readme = (root / "docs" / "throughput.md").read_text()
    assert all(x in readme for x in (f"{ratio:.2f}x", f"{strict:.2f}x", rounds))
    assert rounds in doc.read_text()


@pytest.mark.heavy
def test_without_a_compiler_the_native_tests_skip_with_the_reason(tmp_path):
    env = {**os.environ, "CXX": str(tmp_path / "no-such-c++")}
    test = "tests/test_native.py::test_native_update_is_rebuilt_when_a_checkpoint_replaces_the_"
    test += "optimiser_state"
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", test],
        cwd=Path(__file__).resolve().parents[1],
        env=env,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "1 skipped" in out.stdout and "no C++ compiler" in out.stdout


@pytest.mark.heavy
def test_checkouts_with_the_same_sources_share_one_build(tmp_path, monkeypatch):
    """Two checkouts (two paths, the same source) load one cached build: the second neither
    rebuilds it nor rewrites it."""
    pytest.importorskip("ninja")
    monkeypatch.setenv("TORCH_EXTENSIONS_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("REWDECOMP_QUIET", "1")
    code = (
        "#include <pybind11/pybind11.h>\n"
        "int twice(int x) { return 2 * x; }\n"
        'PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) { m.def("twice", &twice); }\n'
    )
    sources = []
    for checkout in ("a", "b"):
        (tmp_path / checkout).mkdir()
        (tmp_path / checkout / "tiny.cpp").write_text(code)
        sources.append(str(tmp_path / checkout / "tiny.cpp"))
    opts = {"extra_cflags": ["-O0"]}
    try:
        first = native_build._load("rewdecomp_tiny", "test", {**opts, "sources": sources[:1]})
    except Exception as err:  # no compiler here: what the fallback tests cover
        pytest.skip(f"no C++ build: {err}")
    assert first.twice(21) == 42
    name = native_build.cache_name("rewdecomp_tiny", {**opts, "sources": sources[:1]})
    assert name == native_build.cache_name("rewdecomp_tiny", {**opts, "sources": sources[1:]})
    built = tmp_path / "cache" / name / f"{name}.so"
    stamp = built.stat().st_mtime_ns
    second = native_build._load("rewdecomp_tiny", "test", {**opts, "sources": sources[1:]})
    assert second.twice(4) == 8
    assert built.stat().st_mtime_ns == stamp
    assert str(tmp_path / "a") not in (tmp_path / "cache" / name / "build.ninja").read_text()

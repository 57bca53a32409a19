"""The off-policy loop runs a learner written against rewdecomp.algos.learner alone: the one
docs/extending.md shows trains, checkpoints and loads back."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import torch

from rewdecomp.algos import HDPG
from rewdecomp.algos.learner import OffPolicyLearner
from rewdecomp.training.agent import Agent
from rewdecomp.training.registry import ALGORITHMS, AlgorithmInfo, register_algorithm
from tests.helpers import pendulum_env, small_config

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"


def example_source() -> str:
    text = DOC.read_text()
    found = re.search(r"<!-- example: mypkg/learner.py -->\n```python\n(.*?)```", text, re.S)
    assert found, "docs/extending.md lost its learner example"
    return found.group(1)


def test_the_documented_learner_trains_saves_and_loads(tmp_path, monkeypatch):
    package = tmp_path / "mypkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "learner.py").write_text(example_source())
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(ALGORITHMS, "plain", ALGORITHMS.get("plain"))
    register_algorithm(
        AlgorithmInfo("plain", "mypkg.learner:Plain", "Plain", "off_policy"), overwrite=True
    )
    from mypkg.learner import Plain

    cfg = small_config(start_steps=100, batch_size=32)
    agent = Plain(pendulum_env, cfg, seed=1, logdir=tmp_path / "run").learn(300, progress=False)
    assert isinstance(agent.learner, OffPolicyLearner)
    assert agent.num_updates == 201 and len(agent.head_names) == agent.num_components
    loaded = Agent.load(tmp_path / "run" / "checkpoint.pt", env=pendulum_env)
    assert type(loaded) is Plain and loaded.num_steps == 300
    for p, q in zip(agent.actor.parameters(), loaded.actor.parameters(), strict=True):
        assert torch.equal(p, q)
    obs = agent.env.observation_space.sample()
    assert (loaded.predict(obs) == agent.predict(obs)).all()
    sys.modules.pop("mypkg.learner", None)
    sys.modules.pop("mypkg", None)


def test_the_learner_holds_the_networks_and_the_agent_reads_them_through():
    agent = HDPG(pendulum_env, small_config())
    assert agent.actor is agent.learner.actor and agent.nets is agent.learner.nets
    assert set(agent._saved_modules()) == set(agent.learner.modules())
    with pytest.raises(AttributeError, match="'HDPG' object has no attribute 'no_such_thing'"):
        agent.no_such_thing  # noqa: B018

"""The off-policy loop runs a learner written against rewdecomp.algos.learner alone: the one
docs/extending.md shows trains, checkpoints and loads back; one written against the former agent
hooks still trains, with a deprecation warning."""

from __future__ import annotations

import copy
import re
import sys
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
import torch

from rewdecomp.algos import HDPG, OffPolicyAgent, OffPolicyConfig
from rewdecomp.algos.ddpg import Actor, ActorCritic
from rewdecomp.algos.ddpg import update as ddpg_update
from rewdecomp.algos.learner import HookLearner, OffPolicyLearner
from rewdecomp.networks import MultiHeadCritic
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


class FormerHooks(OffPolicyAgent):
    """A learner as the former docs showed: the agent's hooks."""

    algo = "former_hooks"
    Config = OffPolicyConfig
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "dynamic"}

    def _build_networks(self, num_heads: int) -> None:
        cfg = self.config
        self.actor = Actor(self.obs_dim, self.act_dim, cfg.actor_hidden)
        self.critic = MultiHeadCritic(self.obs_dim, self.act_dim, num_heads, **cfg.critic_sizes())
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_opt = cfg.adam(self.actor.parameters(), cfg.actor_lr)
        self.critic_opt = cfg.adam(self.critic.parameters(), cfg.critic_lr)
        self.nets = ActorCritic(*self._saved_modules().values())
        self.resets = 0

    def _explore(self, obs):
        return self.actor(obs)[0].numpy().astype(np.float64)

    def _policy_actions(self, obs, generator):
        return self.actor(self.obs_norm(obs))

    def _update(self, batch, weights):
        return ddpg_update(self.nets, batch, weights, self.config.gamma, self.config.tau)

    def _saved_modules(self):
        return {
            "actor": self.actor,
            "critic": self.critic,
            "actor_target": self.actor_target,
            "critic_target": self.critic_target,
            "actor_opt": self.actor_opt,
            "critic_opt": self.critic_opt,
        }

    def _on_reset(self):
        self.resets += 1


def test_a_learner_written_against_the_former_hooks_still_trains_with_a_warning(tmp_path):
    with pytest.warns(
        DeprecationWarning, match="FormerHooks fills the former OffPolicyAgent hooks"
    ):
        agent = FormerHooks(pendulum_env, small_config(start_steps=100, batch_size=32))
    assert isinstance(agent.learner, HookLearner)
    before = [p.detach().clone() for p in agent.actor.parameters()]
    agent.learn(300, progress=False)
    assert agent.num_updates == 201 and agent.resets >= 1
    assert any(not torch.equal(p, q) for p, q in zip(before, agent.actor.parameters()))
    path = agent.save(tmp_path / "former.pt")
    state = torch.load(path, weights_only=True)
    assert set(state["algo_state"]["modules"]) == set(agent._saved_modules())

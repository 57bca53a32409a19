"""PPO and HD-PPO: one PPO with a K-head value function.

- PPO: the summed reward, K = 1, m = [1]: ordinary PPO.
- HD-PPO: a value head per reward component, per-component GAE, and the hybrid advantage
  A = sum_k m_k A_k with the paper's dynamic weights.
- MH-PPO: K heads with constant m_k = 1 (for ablations).

All three run the same :func:`ppo_update`; the presets differ only in ``heads`` and ``weights``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from rewdecomp.algos.obs_norm import ObsNormalizer
from rewdecomp.algos.ppo_lean import LOG_SQRT_2PI, LeanPPOStep
from rewdecomp.envs.snapshot import SnapshotUnsupportedError, restore_env, snapshot_env
from rewdecomp.envs.vector import LeanSyncVectorEnv, lean_supported
from rewdecomp.losses import hybrid_advantage, multihead_critic_loss, ppo_clip_loss
from rewdecomp.networks import MultiHeadValue, mlp
from rewdecomp.returns import gae
from rewdecomp.training.agent import Agent, NonFiniteLossError
from rewdecomp.training.checkpoint import to_storable
from rewdecomp.training.config import AgentConfig, ConfigError
from rewdecomp.training.ranges import COUNT, FINITE, NON_NEGATIVE, POSITIVE, UNIT, Range
from rewdecomp.training.stopping import stop_requested, stop_signals
from rewdecomp.wrappers import reward_vector


@dataclasses.dataclass
class OnPolicyConfig(AgentConfig):
    """Settings of the PPO family. Defaults: tianshou's MuJoCo PPO (docs/ppo.md)."""

    num_envs: int = 8
    """Training envs in a Gymnasium vector env (tianshou's published run used 64)."""
    vectorization: Literal["sync", "async"] = "sync"
    """Sync or async vector env. Exact resumption needs sync."""
    steps_per_collect: int = 2048
    """Env steps per rollout, over all envs (a multiple of num_envs)."""
    repeats: int = 10
    """Passes over each rollout."""
    minibatch_size: int = 64
    """Transitions per gradient step (at most steps_per_collect)."""
    actor_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the policy mean (tanh)."""
    critic_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the value network (tanh); then one linear output per head."""
    log_std_init: float = -0.5
    """State-independent log standard deviation of the Gaussian policy, initial value."""
    lr: float = 3e-4
    """Adam learning rate of policy and value function."""
    lr_decay: bool = True
    """Linear decay of the learning rate to 0 over the run."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE's lambda."""
    clip: float = 0.2
    """PPO's clipping range epsilon of the probability ratio."""
    vf_coef: float = 0.25
    """Weight of the value loss in the total loss."""
    ent_coef: float = 0.0
    """Weight of the entropy bonus."""
    max_grad_norm: float = 0.5
    """Gradient norm clipping threshold."""
    obs_norm: bool = True
    """Running observation normalisation, saved in the checkpoint."""
    return_norm: bool = True
    """Value heads learn each component's return divided by its running std (docs/ppo.md)."""
    adv_norm: bool = False
    """Normalise the hybrid advantage per minibatch."""
    recompute_advantage: bool = True
    """Recompute values and advantages before each repeat."""
    lean_update: bool = True
    """The minibatch step with its gradients written out (rewdecomp.algos.ppo_lean), equal to
    autograd's to float rounding and faster; False: autograd."""
    eval_every: int = 10_000
    """Evaluate at the first rollout end after every this many env steps."""
    checkpoint_every: int = 50_000
    """Env steps between checkpoints, taken at the first rollout end after them; 0: only at the
    end."""
    log_every: int = 1
    """Rollouts between training logs."""

    RANGES: ClassVar[dict[str, Range]] = {
        "num_envs": COUNT,
        "steps_per_collect": COUNT,
        "repeats": COUNT,
        "minibatch_size": COUNT,
        "actor_hidden": COUNT,
        "critic_hidden": COUNT,
        "log_std_init": FINITE,
        "lr": POSITIVE,
        "gamma": UNIT,
        "gae_lambda": UNIT,
        "clip": POSITIVE,
        "vf_coef": NON_NEGATIVE,
        "ent_coef": NON_NEGATIVE,
        "max_grad_norm": POSITIVE,
        "log_every": COUNT,
    }

    def check_consistency(self) -> None:
        super().check_consistency()
        if self.steps_per_collect % self.num_envs:
            raise ConfigError(
                f"steps_per_collect ({self.steps_per_collect}) must be a multiple of num_envs "
                f"({self.num_envs})"
            )
        if self.minibatch_size > self.steps_per_collect:
            raise ConfigError(
                f"minibatch_size ({self.minibatch_size}) exceeds steps_per_collect "
                f"({self.steps_per_collect}), the transitions of one rollout"
            )

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "tianshou": {},
        # For rewdecomp/AidaWalk-v1 (docs/aida.md): the paper's 3 stacked frames and weight
        # period, the heads learning the raw weighted components (observations are normalised
        # by default), and an initial sigma of 0.2 (0.14 rad at action scale 0.7): with
        # tianshou's 0.61 every episode falls and the policy learns to lunge, never to stand.
        "aida-walk": {
            "frame_stack": 3,
            "weight_period": 20,
            "reward_scale": "raw",
            "log_std_init": -1.6,
        },
    }


class GaussianPolicy(nn.Module):
    """pi(a|s) = N(mu(s), diag(exp(log_std))^2), log_std a free parameter; actions in [-1, 1]
    units (clipped to the bounds when sent to the env). The log-density and entropy are written
    out (no torch.distributions object per call: this network is small and called often)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], log_std_init: float):
        super().__init__()
        self.mu = mlp(obs_dim, hidden, act_dim, activation=nn.Tanh)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The mean action, shape (B, act_dim)."""
        return self.mu(obs)

    def sample(
        self, obs: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(action, log pi(action|obs)), shapes (B, act_dim) and (B,); the noise is drawn from
        ``generator`` (the agent's own, so that seeds trained side by side stay independent)."""
        mu = self.mu(obs)
        eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype).to(mu.device)
        action = mu + self.log_std.exp() * eps
        return action, self.log_prob_of(mu, action)

    def log_prob_of(self, mu: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """sum_i log N(a_i; mu_i, sigma_i^2), shape (B,)."""
        z = (action - mu) * torch.exp(-self.log_std)
        return (-0.5 * z.pow(2) - self.log_std - LOG_SQRT_2PI).sum(-1)

    def entropy(self) -> torch.Tensor:
        """Entropy of the (state-independent) Gaussian: sum_i (log sigma_i + 0.5 log(2 pi e))."""
        return (self.log_std + LOG_SQRT_2PI + 0.5).sum()


def orthogonal_init(module: nn.Module, last_gain: float | None = None) -> None:
    """Orthogonal weights (gain sqrt 2) and zero biases for every linear layer; the last layer's
    weights are then scaled by ``last_gain`` if given (tianshou: 0.01 for the policy mean)."""
    linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
    for m in linears:
        nn.init.orthogonal_(m.weight, gain=math.sqrt(2))
        nn.init.zeros_(m.bias)
    if last_gain is not None:
        with torch.no_grad():
            linears[-1].weight.mul_(last_gain)


def explained_variance(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Per head: 1 - Var[target - pred] / Var[target]; shapes (B, K) -> (K,)."""
    var = target.var(dim=0)
    return torch.where(var > 0, 1.0 - (target - pred).var(dim=0) / var, torch.zeros_like(var))


def ppo_loss(
    policy: nn.Module,
    value: nn.Module,
    batch: dict[str, torch.Tensor],
    cfg: OnPolicyConfig,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The PPO loss of one minibatch: the clipped surrogate on the hybrid advantage
    (:func:`ppo_clip_loss`), plus vf_coef times the summed per-head value loss
    (:func:`multihead_critic_loss`), minus ent_coef times the entropy.

    Shapes: obs (B, obs_dim), actions (B, act_dim), log_prob (B,), advantage (B,) (already
    sum_k m_k A_k), returns (B, K) (in the value heads' scale). Every mean is over the batch
    axis only, so stacked agents (a leading axis N) each get their own loss's gradient.

    Returns (loss, policy_loss, value_loss): the scalar to minimise (summed over stacked
    agents), and the policy and value losses (per agent with stacked agents).
    """
    log_prob = policy.log_prob_of(policy(batch["obs"]), batch["actions"])
    adv = batch["advantage"]
    if cfg.adv_norm:
        adv = (adv - adv.mean(dim=-1, keepdim=True)) / (adv.std(dim=-1, keepdim=True) + 1e-8)
    policy_loss, _, _ = ppo_clip_loss(log_prob, batch["log_prob"], adv, cfg.clip, diagnostics=False)
    _, value_per_head = multihead_critic_loss(value(batch["obs"]), batch["returns"])
    value_loss = value_per_head.sum(dim=-1)
    loss = policy_loss + cfg.vf_coef * value_loss
    if cfg.ent_coef:
        loss = loss - cfg.ent_coef * policy.entropy()
    return loss.sum(), policy_loss, value_loss


def clip_grad_norm(params: list[torch.Tensor], max_norm: float) -> None:
    """Scale the gradients of ``params`` so that their joint 2-norm is at most ``max_norm``."""
    nn.utils.clip_grad_norm_(params, max_norm, foreach=True)


def ppo_update(
    policy: nn.Module,
    value: nn.Module,
    optimizer: torch.optim.Optimizer,
    batch: dict[str, torch.Tensor],
    cfg: OnPolicyConfig,
    clip_grad: Callable[[list[torch.Tensor], float], None] = clip_grad_norm,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One minibatch step on :func:`ppo_loss`, gradient norm clipped to ``max_grad_norm`` by
    ``clip_grad`` (stacked agents clip each agent's own norm: rewdecomp.algos.batched_ppo).
    Returns the detached (policy_loss, value_loss)."""
    loss, policy_loss, value_loss = ppo_loss(policy, value, batch, cfg)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    clip_grad(optimizer.param_groups[0]["params"], cfg.max_grad_norm)
    optimizer.step()
    return policy_loss.detach(), value_loss.detach()


#: The rollout fields a PPO minibatch holds.
MINIBATCH_KEYS = ("obs", "actions", "log_prob", "advantage", "returns")


def flat_rollout(roll: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A rollout's (T, n, ...) fields as (T * n, ...)."""
    T, n = roll["log_prob"].shape
    return {k: v.reshape(T * n, *v.shape[2:]) for k, v in roll.items()}


class OnPolicyAgent(Agent):
    """The shared implementation; use the presets :class:`PPO`, :class:`HDPPO`, :class:`MHPPO`."""

    Config = OnPolicyConfig
    config: OnPolicyConfig
    STEPS_TRAIN_ENV = False  # it steps its vector env; self.env only gives the spaces
    #: rewdecomp.algos.batched_ppo.PPOSeedBatch can stack several seeds of it.
    seed_batch: ClassVar[bool] = True

    def _build(self) -> None:
        cfg, dev = self.config, self.device
        if self._make_env is None:
            raise ConfigError(
                f"{type(self).__name__} builds a vector env of {cfg.num_envs} copies itself: pass "
                "an env id, an EnvRecipe or a factory (a function returning a new env), not an "
                "env object"
            )
        k = len(self.heads)
        self.policy = GaussianPolicy(self.obs_dim, self.act_dim, cfg.actor_hidden, cfg.log_std_init)
        self.value = MultiHeadValue(self.obs_dim, k, hidden=cfg.critic_hidden, activation=nn.Tanh)
        orthogonal_init(self.policy.mu, last_gain=0.01)
        orthogonal_init(self.value)
        self.policy.to(dev)
        self.value.to(dev)
        params = [*self.policy.parameters(), *self.value.parameters()]
        self.optimizer = cfg.adam(params, cfg.lr)
        self.obs_norm = ObsNormalizer(self.obs_dim, cfg.obs_norm)
        self.ret_norm = ObsNormalizer(k, cfg.return_norm)
        fns = [self._make_env] * cfg.num_envs
        if cfg.vectorization == "sync" and lean_supported(self.env):
            self.envs = LeanSyncVectorEnv(fns)
        else:
            vector = (
                gym.vector.SyncVectorEnv
                if cfg.vectorization == "sync"
                else gym.vector.AsyncVectorEnv
            )
            self.envs = vector(fns, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
        self._episodes = np.zeros((cfg.num_envs, self.num_components + 2))  # return, length, comps
        self._last_metrics: dict[str, Any] = {}
        self._pending_snapshots: dict[str, Any] | None = None
        self._warned_inexact = False
        self._lean_step: LeanPPOStep | None = None

    def _policy_actions(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        obs = self.obs_norm(obs)
        a = self.policy(obs) if generator is None else self.policy.sample(obs, generator)[0]
        return a.clamp(-1.0, 1.0)

    def _value_scale(self) -> torch.Tensor:
        """sqrt(Var[R_k]) per head: value outputs times this are returns in reward units."""
        if not self.config.return_norm:
            return torch.ones(len(self.head_names), device=self.device)
        return torch.as_tensor(
            np.sqrt(self.ret_norm.var + 1e-8), dtype=torch.float32, device=self.device
        )

    # ----------------------------------------------------------------- collection
    def _collect(self) -> dict[str, torch.Tensor]:
        """One rollout of ``steps_per_collect`` steps over the vector env."""
        bufs = self._rollout_buffers()
        for t in range(len(bufs["log_prob"])):
            obs_t = self._policy_input()
            with torch.no_grad():
                action, logp = self.policy.sample(obs_t.to(self.device), self.torch_gen)
            self._store_step(bufs, t, obs_t, action, logp)
        return self._finish_rollout(bufs)

    def _rollout_buffers(self) -> dict[str, torch.Tensor]:
        cfg, n = self.config, self.config.num_envs
        T = cfg.steps_per_collect // n
        k = len(self.head_names)
        return {
            "obs": torch.zeros(T, n, self.obs_dim),
            "next_obs": torch.zeros(T, n, self.obs_dim),
            "actions": torch.zeros(T, n, self.act_dim),
            "log_prob": torch.zeros(T, n),
            "rewards": torch.zeros(T, n, k),
            "terminated": torch.zeros(T, n, dtype=torch.bool),
            "truncated": torch.zeros(T, n, dtype=torch.bool),
        }

    def _policy_input(self) -> torch.Tensor:
        """The current observations of the vector env, into the statistics and normalised:
        shape (num_envs, obs_dim)."""
        self.obs_norm.update(self._obs)
        return self.obs_norm(torch.as_tensor(np.asarray(self._obs, np.float32)))

    def _store_step(
        self,
        bufs: dict[str, torch.Tensor],
        t: int,
        obs_t: torch.Tensor,
        action: torch.Tensor,
        logp: torch.Tensor,
    ) -> None:
        """Step the vector env with ``action`` (num_envs, act_dim) and record step ``t``."""
        n = self.config.num_envs
        a = action.cpu().numpy().astype(np.float64)
        next_obs, _, terminated, truncated, info = self.envs.step(self.to_env_action(a))
        vec = reward_vector(info)
        done = terminated | truncated
        real_next = np.array(next_obs, dtype=np.float32, copy=True)
        for i in np.flatnonzero(done):
            real_next[i] = info["final_obs"][i]
        bufs["obs"][t] = obs_t
        bufs["next_obs"][t] = torch.as_tensor(real_next)  # normalised after the rollout
        bufs["actions"][t] = action.cpu()
        bufs["log_prob"][t] = logp.cpu()
        bufs["rewards"][t] = torch.as_tensor(self.heads.rewards(vec), dtype=torch.float32)
        bufs["terminated"][t] = torch.as_tensor(terminated)
        bufs["truncated"][t] = torch.as_tensor(truncated)
        self.heads.observe(vec, done)
        self.num_steps += n
        self._track_episodes(vec, done)
        self._advance_progress(n)
        self._obs = next_obs

    def _finish_rollout(self, bufs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        T, n = bufs["log_prob"].shape
        nxt = bufs["next_obs"]
        bufs["next_obs"] = self.obs_norm(nxt.reshape(-1, self.obs_dim)).reshape(T, n, -1)
        return {k: v.to(self.device) for k, v in bufs.items()}

    def _track_episodes(self, vec: np.ndarray, done: np.ndarray) -> None:
        ep = self._episodes
        ep[:, 0] += vec.sum(axis=1)
        ep[:, 1] += 1
        ep[:, 2:] += vec
        for i in np.flatnonzero(done):
            self._record_episode(float(ep[i, 0]), ep[i, 2:].copy(), int(ep[i, 1]))
            ep[i] = 0.0

    def _advantages(
        self, roll: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Per-component GAE in reward units; returns (A (T, n), returns (T, n, K), A_k)."""
        with torch.no_grad():
            v, nv = self.value(roll["obs"]), self.value(roll["next_obs"])
        return self._advantages_from(roll, v, nv)

    def _advantages_from(
        self, roll: dict[str, torch.Tensor], v: torch.Tensor, nv: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:meth:`_advantages` given the value heads' outputs V(s), V(s'), (T, n, K)."""
        scale = self._value_scale()
        adv_k, ret_k = gae(
            roll["rewards"],
            v * scale,
            nv * scale,
            roll["terminated"],
            roll["truncated"],
            self.config.gamma,
            self.config.gae_lambda,
        )
        m = torch.as_tensor(self.weights, dtype=torch.float32, device=self.device)
        return hybrid_advantage(adv_k, m), ret_k, adv_k

    # ----------------------------------------------------------------- learning
    def learn(self, total_steps: int, progress: bool = True) -> OnPolicyAgent:
        cfg = self.config
        if not self._wants_steps(total_steps):
            return self
        with stop_signals():
            self._open_run(total_steps, progress)
            try:
                if self._needs_reset:
                    self._start_envs()
                while self.num_steps < total_steps:
                    if (signum := stop_requested()) is not None:  # between rollouts: exact
                        self._checkpoint_on_stop()
                        raise self._stopped(signum)
                    self._set_lr(self.optimizer, total_steps)
                    roll = self._collect()
                    self._train_on(roll)
                    self.num_updates += 1
                    if self.num_updates % cfg.log_every == 0:
                        self._log_training()
                    self._maybe_evaluate()
                    self._maybe_checkpoint()
                self._maybe_evaluate(force=True)
                self._maybe_checkpoint(force=True)
                self.write_metrics()
            finally:
                self._close_run()
        return self

    def _set_lr(self, optimizer: torch.optim.Optimizer, total_steps: int) -> None:
        """With ``lr_decay``: lr * (1 - steps taken / total_steps) for the next rollout."""
        if self.config.lr_decay:
            frac = 1.0 - self.num_steps / max(total_steps, 1)
            for g in optimizer.param_groups:
                g["lr"] = self.config.lr * max(frac, 0.0)

    def _start_envs(self) -> None:
        obs, _ = self.envs.reset(seed=[self.seed + i for i in range(self.config.num_envs)])
        if self._pending_snapshots is not None:
            envs = getattr(self.envs, "envs", None)
            if envs is None:
                raise ConfigError("exact resumption of PPO needs vectorization='sync'")
            for env, snap in zip(envs, self._pending_snapshots["envs"]):
                restore_env(env, snap)
            obs = np.asarray(self._pending_snapshots["obs"], dtype=np.float64)
            self._episodes = np.asarray(
                self._pending_snapshots["episodes"], dtype=np.float64
            ).copy()
            self._pending_snapshots = None
        self._obs = obs
        self._needs_reset = False

    def _train_on(self, roll: dict[str, torch.Tensor]) -> None:
        cfg = self.config
        T, n = roll["log_prob"].shape
        flat = flat_rollout(roll)
        sums = torch.zeros(2)
        count = 0
        for repeat in range(cfg.repeats):
            if repeat == 0 or cfg.recompute_advantage:
                adv, ret_k, _ = self._advantages(roll)
                if repeat == 0:
                    raw_returns = ret_k
                flat["advantage"] = adv.reshape(-1)
                flat["returns"] = (ret_k / self._value_scale()).reshape(T * n, -1)
            order = torch.randperm(T * n, generator=self.torch_gen).to(self.device)
            shuffled = {k: flat[k][order] for k in MINIBATCH_KEYS}
            for start in range(0, T * n, cfg.minibatch_size):
                end = start + cfg.minibatch_size
                batch = {k: v[start:end] for k, v in shuffled.items()}
                losses = self._minibatch_step(batch)
                sums += torch.stack(losses).cpu()
                count += 1
            self._check_finite(sums / count, repeat)
        self._after_training(flat, raw_returns, sums / count)

    def _minibatch_step(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """One gradient step on ``batch``: :class:`LeanPPOStep` where the config and networks
        allow it, else :func:`ppo_update` through autograd."""
        cfg = self.config
        if not (cfg.lean_update and LeanPPOStep.supported(self.policy, self.value)):
            return ppo_update(self.policy, self.value, self.optimizer, batch, cfg)
        lean = self._lean_step
        if lean is None or not lean.serves(self.policy, self.value, self.optimizer, cfg):
            lean = self._lean_step = LeanPPOStep(self.policy, self.value, self.optimizer, cfg)
        return lean(batch)

    def _check_finite(self, mean_losses: torch.Tensor, repeat: int) -> None:
        """Stop on a non-finite (policy, value) loss; the last good checkpoint stays."""
        if not bool(torch.isfinite(mean_losses).all()):
            raise NonFiniteLossError(
                f"non-finite loss at step {self.num_steps} (rollout {self.num_updates + 1}, "
                f"epoch {repeat + 1}): mean policy loss {mean_losses[0].item()}, mean value "
                f"loss {mean_losses[1].item()}; the last good checkpoint is kept"
            )

    def _after_training(
        self, flat: dict[str, torch.Tensor], raw_returns: torch.Tensor, mean_losses: torch.Tensor
    ) -> None:
        """The return statistics, and diagnostics of the updated policy on the whole rollout."""
        cfg = self.config
        self.ret_norm.update(raw_returns.reshape(-1, raw_returns.shape[-1]).cpu().numpy())
        with torch.no_grad():
            mu = self.policy(flat["obs"])
            log_prob = self.policy.log_prob_of(mu, flat["actions"])
            _, clip_fraction, approx_kl = ppo_clip_loss(
                log_prob, flat["log_prob"], flat["advantage"], cfg.clip
            )
            v = self.value(flat["obs"])
            self._last_metrics = {
                "policy_loss": mean_losses[0],
                "value_loss": mean_losses[1],
                "value_loss_per_head": (v - flat["returns"]).pow(2).mean(dim=0),
                "entropy": self.policy.entropy(),
                "clip_fraction": clip_fraction,
                "approx_kl": approx_kl,
                "explained_variance": explained_variance(v, flat["returns"]),
                "value_per_head": (v * self._value_scale()).mean(dim=0),
            }

    def _log_training(self) -> None:
        step, log, m = self.num_steps, self.logger, self._last_metrics
        log.scalar("perf/steps_per_second", self._steps_per_second(), step)
        log.per_component("weights", self.component_names, self.weight_scheduler.weights, step)
        log.scalars(
            {
                "losses/policy": m["policy_loss"].item(),
                "losses/value": m["value_loss"].item(),
                "losses/entropy": m["entropy"].item(),
                "losses/approx_kl": m["approx_kl"].item(),
                "losses/clip_fraction": m["clip_fraction"].item(),
                "losses/lr": self.optimizer.param_groups[0]["lr"],
                "losses/policy_std": self.policy.log_std.exp().mean().item(),
            },
            step,
        )
        log.per_component(
            "losses/value_head", self.head_names, m["value_loss_per_head"].cpu(), step
        )
        log.per_component(
            "losses/explained_variance", self.head_names, m["explained_variance"].cpu(), step
        )
        log.per_component("value", self.head_names, m["value_per_head"].cpu(), step)

    # ----------------------------------------------------------------- state
    def _env_snapshots(self) -> tuple[dict[str, Any] | None, str]:
        """The running episodes' exact state, or None and the reason it cannot be captured."""
        if self._needs_reset:
            return None, ""  # no episode in progress
        envs = getattr(self.envs, "envs", None)
        if envs is None:
            return None, "an async vector env's envs run in other processes (use 'sync')"
        try:
            snaps = [snapshot_env(env) for env in envs]
        except SnapshotUnsupportedError as exc:
            return None, str(exc)
        obs = np.asarray(self._obs, dtype=np.float64)
        return {"envs": snaps, "obs": obs, "episodes": self._episodes.copy()}, ""

    def _algo_state(self, include_buffer: bool) -> dict[str, Any]:
        snapshots, why_not = self._env_snapshots()
        if why_not and not self._warned_inexact:
            self._warned_inexact = True
            self._warn(
                f"checkpoints cannot hold the envs' state ({why_not}): a resumed run starts new "
                "episodes instead of continuing these exactly"
            )
        return {
            "policy": self.policy.state_dict(),
            "value": self.value.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "weights": to_storable(self.weight_scheduler.state_dict()),
            "obs_norm": to_storable(self.obs_norm.state_dict()),
            "ret_norm": to_storable(self.ret_norm.state_dict()),
            "envs": to_storable(snapshots),
            "envs_inexact": why_not,
        }

    def _load_algo_state(self, state: dict[str, Any]) -> None:
        self.policy.load_state_dict(state["policy"])
        self.value.load_state_dict(state["value"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.weight_scheduler.load_state_dict(state["weights"])
        self.obs_norm.load_state_dict(state["obs_norm"])
        self.ret_norm.load_state_dict(state["ret_norm"])
        self._pending_snapshots = state["envs"]
        if state.get("envs_inexact"):
            self._warn(
                f"this checkpoint holds no env state ({state['envs_inexact']}): the resumed run "
                "starts new episodes"
            )


class PPO(OnPolicyAgent):
    """PPO on the summed reward: the K = 1 case of the shared implementation."""

    algo = "ppo"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "sum", "weights": "static"}


class MHPPO(OnPolicyAgent):
    """PPO with a K-head value function and constant m_k = 1 (an ablation)."""

    algo = "mhppo"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "static"}


class HDPPO(OnPolicyAgent):
    """HD-PPO: K value heads, per-component GAE and A = sum_k m_k A_k with dynamic m_k."""

    algo = "hdppo"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "dynamic"}

"""What every rewdecomp algorithm shares: envs, evaluation, logging, checkpoints, resumption.

An algorithm subclasses :class:`Agent`, builds its networks in ``_build``, writes its training
loop in ``learn`` using the helpers here (``_record_episode``, ``_maybe_evaluate``,
``_maybe_checkpoint``, ``_log_every``), and adds its own state in ``_algo_state`` /
``_load_algo_state``.
"""

from __future__ import annotations

import abc
import functools
import json
import math
import os
import platform
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch

import rewdecomp
from rewdecomp.envs.recipe import EnvRecipe
from rewdecomp.errors import (
    CheckpointError,
    ConfigError,
    DecompositionError,
    EnvError,
    RewdecompWarning,
    TrainingStoppedError,
    WriteError,
)
from rewdecomp.training.checkpoint import load_checkpoint, save_checkpoint, write_text_atomic
from rewdecomp.training.config import BaseConfig
from rewdecomp.training.envs import EnvSource, build_env, env_label, recipe_of, reward_vector_env
from rewdecomp.training.evaluation import EvalResult, run_episodes
from rewdecomp.training.heads import Heads
from rewdecomp.training.loading import (
    class_for,
    resume_mismatch,
    saved_config_dict,
    saved_env,
    set_threads,
)
from rewdecomp.training.logger import Logger
from rewdecomp.training.registry import algorithm_class
from rewdecomp.training.run_lock import claim, release
from rewdecomp.training.seeding import (
    generator_state,
    restore_generator,
    restore_torch_rng,
    seed_everything,
    torch_rng_state,
)
from rewdecomp.weights import DynamicWeights, StaticWeights

#: Older name of :data:`~rewdecomp.training.envs.EnvSource`.
EnvSpec = EnvSource
CHECKPOINT_NAME = "checkpoint.pt"
METRICS_NAME = "metrics.json"
#: The policy at its best test evaluation so far (no replay buffer): for evaluation, not resuming.
BEST_NAME = "best.pt"
#: Folder of the policies kept at every evaluation (``keep_policies``).
POLICIES_DIR = "policies"


class NonFiniteLossError(FloatingPointError):
    """A loss became NaN or infinite; the run stops without overwriting its last checkpoint."""


class Agent(abc.ABC):
    """Base of every algorithm. See the module docstring."""

    algo: ClassVar[str] = ""
    Config: ClassVar[type[BaseConfig]] = BaseConfig
    #: config fields that define the algorithm (DDPG: one summed-reward head, ...).
    PRESET: ClassVar[dict[str, Any]] = {}
    #: whether training steps ``self.env`` (so that its RNG is part of the run's state).
    STEPS_TRAIN_ENV: ClassVar[bool] = True

    def __init__(
        self,
        env: EnvSource | gym.Env,
        config: BaseConfig | None = None,
        seed: int = 0,
        logdir: str | os.PathLike[str] | None = None,
        device: str = "cpu",
        eval_env: gym.Env | None = None,
        threads: int | None = None,
    ) -> None:
        """Args:
        env: an env id (``"package.module:EnvId"`` imports the module first), an
            :class:`~rewdecomp.envs.recipe.EnvRecipe`, a zero-argument factory (an importable
            module-level function is recorded by name, so checkpoints rebuild it), or an env
            object wrapped in ``RewardVector`` together with ``eval_env``.
        config: the algorithm's config (its defaults if None).
        seed: seeds torch, NumPy and the envs.
        logdir: run folder for TensorBoard, checkpoints and metrics (None: nothing written).
        device: "cpu" or "cuda".
        eval_env: with an env object, a second instance for evaluation.
        threads: torch CPU threads for this process (None: torch's choice).
        """
        if not self.algo:
            raise ConfigError(
                f"{type(self).__name__} is a shared implementation; use a registered algorithm "
                "(rewdecomp.algos: DDPG, MHDDPG, HDPG, PPO, MHPPO, HDPPO)"
            )
        set_threads(threads)
        config = config if config is not None else self.Config()
        if not isinstance(config, self.Config):
            raise ConfigError(f"{type(self).__name__} takes a {self.Config.__name__}")
        self.config = config.with_algorithm(type(self).__name__, self.PRESET)
        self.seed = int(seed)
        self.device = torch.device(device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise ConfigError("--device cuda was asked for, but torch sees no CUDA device")
        cfg = self.config
        if isinstance(env, gym.Env):
            if eval_env is None:
                raise ConfigError(
                    "pass eval_env= (a second instance) with an env object, or pass an env id "
                    "or a factory so that rewdecomp can build the evaluation env itself"
                )
            self.env_recipe: EnvRecipe | None = None
            self.env = reward_vector_env(env)
            self.eval_env = reward_vector_env(eval_env)
            self._make_env: Callable[[], gym.Env] | None = None
            self._factory: Callable[[], gym.Env] | None = None
        else:
            self.env_recipe = recipe_of(env)
            self._factory = None if isinstance(env, (str, EnvRecipe)) else env
            source = self.env_recipe if self.env_recipe is not None else env
            self._make_env = functools.partial(build_env, source, cfg.env_kwargs, cfg.frame_stack)
            self.env = self._make_env()
            self.eval_env = self._make_env()
        self.env_id = self.env_recipe.label if self.env_recipe else env_label(self.env, env)
        self.decomposition = self.env.get_wrapper_attr("decomposition")
        self.component_names: tuple[str, ...] = self.decomposition.names
        self.num_components = len(self.component_names)
        space = self.env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise ConfigError(f"{self.algo} needs a continuous (Box) action space, got {space}")
        self.act_low = space.low.astype(np.float64)
        self.act_high = space.high.astype(np.float64)
        self.obs_dim = int(np.prod(self.env.observation_space.shape))
        self.act_dim = int(np.prod(space.shape))

        self.rng = seed_everything(self.seed)
        self.torch_gen = torch.Generator().manual_seed(self.seed)
        # predict(deterministic=False) draws from its own stream, never from training's.
        self.predict_gen = torch.Generator().manual_seed(self.seed + 2**32)
        self.logdir = Path(logdir) if logdir is not None else None
        self.logger = Logger(None)
        self.num_steps = 0
        self.num_episodes = 0
        self.num_updates = 0
        self.evaluations: list[dict[str, Any]] = []
        self.best_return = -math.inf
        self.wall_time = 0.0
        self._last_checkpoint_step = 0
        self._needs_reset = True
        #: Where a run made by ``continue_from`` started: checkpoint, step, changed settings.
        self.continued_from: dict[str, Any] | None = None
        self.heads = Heads(cfg, self.decomposition, self.env_id)
        """The heads, the rewards they learn from and the weights m_k that mix them."""
        self._build()

    # ----------------------------------------------------------------- to implement
    @abc.abstractmethod
    def _build(self) -> None:
        """Create networks, optimisers and algorithm state."""

    @abc.abstractmethod
    def learn(self, total_steps: int, progress: bool = True) -> Agent:
        """Train until ``total_steps`` env steps have been taken in all."""

    @abc.abstractmethod
    def _policy_actions(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        """Actions in [-1, 1], shape (n, act_dim), for raw obs (n, obs_dim): the deterministic
        policy if ``generator`` is None, else actions sampled with ``generator`` (and no other
        random state)."""

    @abc.abstractmethod
    def _algo_state(self, include_buffer: bool) -> dict[str, Any]: ...

    @abc.abstractmethod
    def _load_algo_state(self, state: dict[str, Any]) -> None: ...

    # ----------------------------------------------------------------- heads and weights
    @property
    def head_names(self) -> tuple[str, ...]:
        """One name per head (:attr:`Heads.names`)."""
        return self.heads.names

    @property
    def weight_scheduler(self) -> DynamicWeights | StaticWeights:
        """The weights' scheduler, which watches all K components (:attr:`Heads.scheduler`)."""
        return self.heads.scheduler

    @property
    def weights(self) -> np.ndarray:
        """The m_k the loss uses now, one per head ([1] with a single summed head)."""
        return self.heads.weights

    def head_reward_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per head, the bounds of the rewards it learns from (:meth:`Heads.reward_bounds`)."""
        return self.heads.reward_bounds()

    # ----------------------------------------------------------------- actions
    def to_env_action(self, action: np.ndarray) -> np.ndarray:
        """Policy actions in [-1, 1] to the env's bounds."""
        a = np.clip(action, -1.0, 1.0)
        return self.act_low + (a + 1.0) * 0.5 * (self.act_high - self.act_low)

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Env-scale actions for ``obs`` of shape (obs_dim,) or (n, obs_dim). With
        ``deterministic=False`` the actions are sampled from a generator of their own, so calling
        it leaves training's random streams (and so a resumed run) unchanged."""
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        t = torch.as_tensor(x.reshape(-1, self.obs_dim), device=self.device)
        with torch.no_grad():
            gen = None if deterministic else self.predict_gen
            a = self._policy_actions(t, gen).cpu().numpy().astype(np.float64)
        out = self.to_env_action(a)
        return out[0] if single else out

    # ----------------------------------------------------------------- evaluation
    def build_env(self, **extra_kwargs: Any) -> gym.Env:
        """A new env like the training env (same recipe, env_kwargs and frame stacking), with
        ``extra_kwargs`` for ``gym.make`` on top (e.g. ``render_mode="rgb_array"``)."""
        source: Any = self.env_recipe if self.env_recipe is not None else self._factory
        if source is None:
            raise ConfigError(
                f"{self.env_id} was passed as an env object; rewdecomp cannot build another one"
            )
        cfg = self.config
        return build_env(source, {**cfg.env_kwargs, **extra_kwargs}, cfg.frame_stack)

    def evaluate(
        self,
        episodes: int | None = None,
        seed: int | None = None,
        env: gym.Env | None = None,
        frame_hook: Callable[[np.ndarray], None] | None = None,
    ) -> EvalResult:
        """Deterministic episodes on the evaluation env (a separate instance)."""
        n = episodes if episodes is not None else self.config.eval_episodes
        base = seed if seed is not None else self.seed + 1_000_000 + 1_000 * len(self.evaluations)
        return run_episodes(
            env or self.eval_env,
            lambda o: self.predict(o, deterministic=True),
            n,
            base,
            self.num_components,
            frame_hook=frame_hook,
        )

    def _evaluation_due(self, force: bool = False) -> bool:
        """Whether :meth:`_maybe_evaluate` evaluates now."""
        every = self.config.eval_every
        last = self.evaluations[-1]["step"] if self.evaluations else 0
        due = every > 0 and self.num_steps // every > last // every
        already = last == self.num_steps and bool(self.evaluations)
        return (due or force) and not already and self.config.eval_episodes > 0

    def _maybe_evaluate(self, force: bool = False) -> EvalResult | None:
        if not self._evaluation_due(force):
            return None
        result = self.evaluate()
        improved = result.mean > self.best_return
        self.best_return = max(self.best_return, result.mean)
        record = {
            "step": self.num_steps,
            "mean": result.mean,
            "std": result.std,
            "components": result.component_means().tolist(),
            "length": float(result.lengths.mean()),
        }
        self.evaluations.append(record)
        step = self.num_steps
        self.logger.scalars(
            {
                "eval/return": result.mean,
                "eval/return_std": result.std,
                "eval/best_return": self.best_return,
                "eval/episode_length": record["length"],
            },
            step,
        )
        self.logger.per_component(
            "eval/component_return", self.component_names, record["components"], step
        )
        if improved and self.logdir is not None:
            self.save(self.logdir / BEST_NAME, include_buffer=False)
        if self.config.keep_policies and self.logdir is not None:
            self.save(snapshot_path(self.logdir, step), include_buffer=False)
        if self._progress is not None:
            self._progress.set_postfix_str(self._postfix(), refresh=False)
        return result

    # ----------------------------------------------------------------- logging, progress
    _progress: Any = None

    def _wants_steps(self, total_steps: int) -> bool:
        """Check a ``learn(total_steps)`` budget: an error unless it is a positive integer and
        at least the steps already taken; False when there is nothing left to do (then nothing,
        not even a checkpoint, is written)."""
        if isinstance(total_steps, bool) or not isinstance(total_steps, (int, np.integer)):
            raise ConfigError(f"total_steps must be an integer, got {total_steps!r}")
        if total_steps < 1:
            raise ConfigError(
                f"total_steps must be >= 1 (the run's total env steps), got {total_steps}"
            )
        if total_steps < self.num_steps:
            raise ConfigError(
                f"this run has already taken {self.num_steps:,} env steps and total_steps counts "
                f"all of them: ask for more than {self.num_steps:,}, not {total_steps:,} (the "
                "saved checkpoints are left as they are)"
            )
        return total_steps > self.num_steps

    def _warn(self, message: str) -> None:
        """A warning about this run, also written to its TensorBoard text log."""
        warnings.warn(f"{self.algo} {self.env_id}: {message}", RewdecompWarning, stacklevel=3)
        self.logger.text("warnings", message, self.num_steps)

    def _open_run(self, total_steps: int, progress: bool) -> None:
        """Claim the run folder (RunFolderInUseError if a live process holds it, before anything
        is written), open its logs and the progress bar."""
        if self.logdir is not None:
            claim(self.logdir)
            self._claimed = True
            self.logger = Logger(self.logdir, purge_step=self.num_steps or None)
            self.logger.config(
                {"algo": self.algo, "env": self.env_id, "seed": self.seed, **self.config.to_dict()}
            )
            write_text_atomic(self.logdir / "config.json", json.dumps(self._run_info(), indent=2))
        self._total_steps = total_steps
        self._sps_clock = (time.perf_counter(), self.num_steps)
        self._run_clock = time.perf_counter()
        if progress:
            from tqdm.auto import tqdm

            self._progress = tqdm(
                total=total_steps,
                initial=self.num_steps,
                desc=f"{self.algo} {self.env_id} s{self.seed}",
                unit="step",
                dynamic_ncols=True,
                mininterval=1.0,
            )

    def _close_run(self) -> None:
        self._tick_wall_time()
        if self._progress is not None:
            self._progress.close()
            self._progress = None
        self.logger.close()
        if self._claimed:
            self._claimed = False
            release(self.logdir)

    _claimed = False

    def _tick_wall_time(self) -> None:
        now = time.perf_counter()
        self.wall_time += now - getattr(self, "_run_clock", now)
        self._run_clock = now

    def _postfix(self) -> str:
        last = self.evaluations[-1]["mean"] if self.evaluations else float("nan")
        return f"eval {last:.1f} best {self.best_return:.1f}"

    def _advance_progress(self, n: int = 1) -> None:
        if self._progress is not None:
            self._progress.update(n)

    def _steps_per_second(self) -> float:
        t0, s0 = self._sps_clock
        now = time.perf_counter()
        sps = (self.num_steps - s0) / max(now - t0, 1e-9)
        self._sps_clock = (now, self.num_steps)
        return sps

    def _record_episode(self, ret: float, components: np.ndarray, length: int) -> None:
        self.num_episodes += 1
        step = self.num_steps
        self.logger.scalars({"train/episode_return": ret, "train/episode_length": length}, step)
        self.logger.per_component("train/component_return", self.component_names, components, step)

    # ----------------------------------------------------------------- checkpoints
    def _checkpoint_path(self) -> Path | None:
        return self.logdir / CHECKPOINT_NAME if self.logdir is not None else None

    def _checkpoint_due(self, force: bool = False) -> bool:
        """Whether :meth:`_maybe_checkpoint` saves now (given a run folder)."""
        every = self.config.checkpoint_every
        due = every > 0 and self.num_steps - self._last_checkpoint_step >= every
        return (due or force) and self.logdir is not None

    def _maybe_checkpoint(self, force: bool = False) -> None:
        """Called at safe points (where the state can be captured exactly)."""
        path = self._checkpoint_path()
        if path is None or not self._checkpoint_due(force):
            return
        if not path.parent.is_dir():
            raise WriteError(
                f"could not write {path}: the run folder {path.parent} no longer exists"
            )
        self._last_checkpoint_step = self.num_steps
        self._tick_wall_time()
        self.save(path)
        self.write_metrics()

    def _checkpoint_on_stop(self) -> None:
        """The checkpoint written when a stop signal arrives: where the loop is, mid-episode
        included where the env allows an exact snapshot (off-policy learners)."""
        self._snapshot_episode = True
        try:
            self._maybe_checkpoint(force=True)
        finally:
            self._snapshot_episode = False

    def _stopped(self, signum: int) -> TrainingStoppedError:
        return TrainingStoppedError(signum, self.num_steps, self.logdir)

    _snapshot_episode = False

    def state_dict(self, include_buffer: bool = True) -> dict[str, Any]:
        return {
            "algo": self.algo,
            "env_id": self.env_id,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "component_names": list(self.component_names),
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "counters": {
                "num_steps": self.num_steps,
                "num_episodes": self.num_episodes,
                "num_updates": self.num_updates,
                "last_checkpoint_step": self._last_checkpoint_step,
                "wall_time": self.wall_time,
            },
            "evaluations": self.evaluations,
            "best_return": self.best_return,
            "env_recipe": self.env_recipe.to_dict() if self.env_recipe else None,
            "continued_from": self.continued_from,
            "rng": {
                "numpy": generator_state(self.rng),
                "torch": torch_rng_state(),
                "torch_gen": self.torch_gen.get_state(),
                "env": generator_state(self.env.unwrapped.np_random)
                if self.STEPS_TRAIN_ENV
                else None,
            },
            "algo_state": self._algo_state(include_buffer),
            "versions": _versions(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["algo"] != self.algo:
            raise CheckpointError(f"checkpoint is of {state['algo']!r}, not {self.algo!r}")
        saved_env = state.get("env_recipe") or state["env_id"]
        mine = self.env_recipe.to_dict() if self.env_recipe else self.env_id
        other_env = (
            f" (trained on {saved_env}, this env is {mine}; pass the training env with env=, "
            "or --env/--decomposition to rewdecomp eval)"
        )
        if tuple(state["component_names"]) != self.component_names:
            raise CheckpointError(
                f"checkpoint has components {list(state['component_names'])}, the env has "
                f"{list(self.component_names)}{other_env}"
            )
        if (state["obs_dim"], state["act_dim"]) != (self.obs_dim, self.act_dim):
            raise CheckpointError(
                f"checkpoint expects obs/action sizes {(state['obs_dim'], state['act_dim'])}, "
                f"the env has {(self.obs_dim, self.act_dim)}{other_env}"
            )
        c = state["counters"]
        self.num_steps, self.num_episodes = int(c["num_steps"]), int(c["num_episodes"])
        self.num_updates = int(c["num_updates"])
        self._last_checkpoint_step = int(c["last_checkpoint_step"])
        self.wall_time = float(c["wall_time"])
        self.evaluations = list(state["evaluations"])
        self.best_return = float(state["best_return"])
        self.continued_from = state.get("continued_from")
        restore_generator(self.rng, state["rng"]["numpy"])
        restore_torch_rng(state["rng"]["torch"])
        self.torch_gen.set_state(state["rng"]["torch_gen"])
        if self.STEPS_TRAIN_ENV and state["rng"].get("env") is not None:
            restore_generator(self.env.unwrapped.np_random, state["rng"]["env"])
        self._load_algo_state(state["algo_state"])
        self._needs_reset = True

    def save(self, path: str | os.PathLike[str], include_buffer: bool = True) -> Path:
        """Write a checkpoint: everything to continue training (``include_buffer=False`` leaves
        out the replay buffer, for a small file to evaluate or deploy)."""
        return save_checkpoint(self.state_dict(include_buffer), path)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        env: EnvSource | None = None,
        logdir: str | os.PathLike[str] | None = None,
        device: str = "cpu",
        threads: int | None = None,
    ) -> Agent:
        """Rebuild an agent from a checkpoint: its env from the recipe the checkpoint records
        (an id, a decomposition path, an importable factory) unless ``env`` is given. Called
        on an algorithm class it refuses another algorithm's checkpoint; ``Agent.load`` takes
        any."""
        state = load_checkpoint(path, map_location=device)
        agent_cls = class_for(cls, state["algo"], path)
        config = agent_cls.Config.from_dict(saved_config_dict(state))
        agent = agent_cls._rebuild(state, path, config, env, logdir, device, threads)
        agent.load_state_dict(state)
        return agent

    @classmethod
    def _rebuild(
        cls,
        state: dict[str, Any],
        path: str | os.PathLike[str],
        config: BaseConfig,
        env: EnvSource | None,
        logdir: str | os.PathLike[str] | None,
        device: str,
        threads: int | None,
    ) -> Agent:
        """A fresh agent of this class with ``config`` on the env of checkpoint ``state`` (read
        from ``path``) unless ``env`` is given; its state is not loaded yet."""
        source = env if env is not None else saved_env(state, path, cls)
        try:
            return cls(
                source, config, seed=int(state["seed"]), logdir=logdir, device=device,
                threads=threads,
            )  # fmt: skip
        except (EnvError, DecompositionError) as exc:
            if env is not None:
                raise
            raise CheckpointError(
                f"cannot rebuild the training env of {path} ({exc}); pass it with "
                f"{cls.__name__}.load(path, env=...), or --env/--decomposition to "
                "rewdecomp eval"
            ) from exc

    # ----------------------------------------------------------------- results
    def _run_info(self) -> dict[str, Any]:
        return {
            "algo": self.algo,
            "env": self.env_id,
            "env_recipe": self.env_recipe.to_dict() if self.env_recipe else None,
            "seed": self.seed,
            "device": str(self.device),
            "threads": torch.get_num_threads(),
            "components": list(self.component_names),
            "config": self.config.to_dict(),
            **({"continued_from": self.continued_from} if self.continued_from else {}),
            "versions": _versions(),
        }

    def metrics(self) -> dict[str, Any]:
        """The run's results: evaluation curve, best average and final test return."""
        final = self.evaluations[-1] if self.evaluations else None
        return {
            **self._run_info(),
            "num_steps": self.num_steps,
            "num_episodes": self.num_episodes,
            "num_updates": self.num_updates,
            "wall_time_s": self.wall_time,
            "best_return": self.best_return if self.evaluations else None,
            "final_return": final["mean"] if final else None,
            "final_components": dict(zip(self.component_names, final["components"]))
            if final
            else None,
            "evaluations": self.evaluations,
        }

    def write_metrics(self) -> None:
        if self.logdir is not None:
            text = json.dumps(self.metrics(), indent=2)
            write_text_atomic(self.logdir / METRICS_NAME, text)


def snapshot_path(logdir: str | os.PathLike[str], step: int) -> Path:
    """Where ``keep_policies`` saves the policy evaluated at env step ``step``."""
    return Path(logdir) / POLICIES_DIR / f"step-{step:09d}.pt"


def policy_snapshots(logdir: str | os.PathLike[str]) -> list[tuple[int, Path]]:
    """The policies ``keep_policies`` saved in run folder ``logdir``: (env step, path), by step."""
    found = []
    for path in (Path(logdir) / POLICIES_DIR).glob("step-*.pt"):
        digits = path.stem.removeprefix("step-")
        if digits.isdigit():
            found.append((int(digits), path))
    return sorted(found)


def _versions() -> dict[str, str]:
    import mujoco

    return {
        "rewdecomp": rewdecomp.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


__all__ = [
    "Agent",
    "CheckpointError",
    "NonFiniteLossError",
    "algorithm_class",
    "build_env",
    "resume_mismatch",
    "set_threads",
]

"""Running an exported policy (:mod:`rewdecomp.export`) from its folder alone: the model through
onnxruntime, with no torch in the process, at the env's control rate.

:class:`PolicyBundle` loads a bundle and maps observations to actions. :class:`BundleController`
drives an env built from the bundle's manifest, through the loop faults of
:class:`rewdecomp.envs.loop_faults.LoopFaults` (latency, IMU noise, encoder quantisation,
dropped frames) and optionally another control rate, timing every inference; it has the
methods the AIDA challenge harness asks of a controller (``make_env``, ``reset``, ``act``), so
``rewdecomp.studies.aida.challenges.run_trial(trial, BundleController(...))`` scores it as it scores
any controller. With ``realtime`` it keeps the control period on the wall clock, as a robot's
loop does, and counts the periods it overran.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.envs.loop_faults import LoopFaults
from rewdecomp.envs.push_training import trial_kwargs
from rewdecomp.errors import ConfigError

__all__ = ["BundleController", "PolicyBundle", "latency_summary"]

MANIFEST = "manifest.json"


class PolicyBundle:
    """An exported policy: ``bundle(obs)`` gives the env action for one observation (obs_dim,)
    or a batch (n, obs_dim). ONNX models run on onnxruntime (one thread by default, as on a
    robot's spare core); TorchScript ones need torch."""

    def __init__(self, folder: str | os.PathLike[str], threads: int = 1) -> None:
        self.folder = Path(folder)
        path = self.folder / MANIFEST
        if not path.is_file():
            raise ConfigError(f"{self.folder} holds no {MANIFEST}: not an exported policy")
        self.manifest: dict[str, Any] = json.loads(path.read_text())
        if self.manifest.get("format") != "rewdecomp-policy":
            raise ConfigError(f"{path} is not a rewdecomp policy manifest")
        self.obs_dim = int(self.manifest["input"]["shape"][1])
        self.act_dim = int(self.manifest["output"]["shape"][1])
        model = self.folder / self.manifest["model"]
        kind = self.manifest["model_format"]
        if kind == "onnx":
            try:
                import onnxruntime as ort
            except ModuleNotFoundError:
                raise ConfigError(
                    "running an ONNX bundle needs onnxruntime: pip install 'rewdecomp[deploy]'"
                ) from None
            options = ort.SessionOptions()
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
            self._session = ort.InferenceSession(
                str(model), options, providers=["CPUExecutionProvider"]
            )
            self._run = self._run_onnx
        elif kind == "torchscript":
            import torch

            torch.set_num_threads(threads)
            self._module = torch.jit.load(str(model))
            self._run = self._run_torchscript
        else:
            raise ConfigError(f"{path}: unknown model_format {kind!r}")

    def _run_onnx(self, x: np.ndarray) -> np.ndarray:
        return self._session.run(None, {"obs": x})[0]

    def _run_torchscript(self, x: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            return self._module(torch.from_numpy(x)).numpy()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        x = np.ascontiguousarray(x.reshape(-1, self.obs_dim))
        if x.shape[1] != self.obs_dim:
            raise ConfigError(f"the bundle takes {self.obs_dim} observation entries, got {x.shape}")
        out = self._run(x).astype(np.float64)
        return out[0] if single else out

    @property
    def control_hz(self) -> float | None:
        return self.manifest.get("control_hz")


def latency_summary(seconds: list[float]) -> dict[str, float]:
    """p50, p99 and max of inference times, in milliseconds."""
    if not seconds:
        return {"p50_ms": float("nan"), "p99_ms": float("nan"), "max_ms": float("nan"), "n": 0}
    ms = np.asarray(seconds) * 1e3
    return {
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "n": len(ms),
    }


class BundleController:
    """``bundle`` in the env its manifest records, through ``faults``; ``control_hz`` runs the
    loop at another rate (the env's ``control_hz``: the policy's period in the simulator), and
    ``realtime`` paces each period on the wall clock. ``latencies`` collects every inference
    time (s), ``overruns`` the periods whose inference and step outlasted the period."""

    def __init__(
        self,
        bundle: PolicyBundle,
        faults: LoopFaults | Mapping[str, Any] | None = None,
        control_hz: float | None = None,
        realtime: bool = False,
        env_overrides: Mapping[str, Any] | None = None,
    ) -> None:
        self.bundle = bundle
        self.faults = LoopFaults.of(faults)
        self.control_hz = control_hz
        self.realtime = realtime
        self.env_overrides = dict(env_overrides or {})
        self.latencies: list[float] = []
        self.overruns = 0
        self._deadline: float | None = None

    def env_id_and_kwargs(self, kwargs: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
        env = self.bundle.manifest["env"]
        recipe = env["recipe"]
        env_id = recipe["id"] if isinstance(recipe, dict) else recipe
        merged = {**trial_kwargs(env["env_kwargs"]), **kwargs, **self.env_overrides}
        # the loop's faults are this runner's, never those the policy was trained through
        merged.pop("loop_faults", None)
        if self.faults.active:
            merged["loop_faults"] = self.faults.to_dict()
        if self.control_hz is not None:
            merged["control_hz"] = self.control_hz
        return env_id, merged

    def make_env(self, kwargs: Mapping[str, Any]):
        from rewdecomp.training.envs import build_env

        env_id, merged = self.env_id_and_kwargs(kwargs)
        frames = int(self.bundle.manifest["env"].get("frame_stack_wrapper", 1))
        return build_env(env_id, merged, frames)

    def reset(self, env: Any) -> None:
        self._deadline = None

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        start = time.perf_counter()
        action = self.bundle(obs)
        self.latencies.append(time.perf_counter() - start)
        if self.realtime:
            self._pace(env.unwrapped.dt)
        return action

    def _pace(self, period: float) -> None:
        now = time.perf_counter()
        if self._deadline is None:
            self._deadline = now + period
            return
        if now > self._deadline:
            self.overruns += 1
            self._deadline = now + period
            return
        time.sleep(self._deadline - now)
        self._deadline += period

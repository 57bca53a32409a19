"""A trained policy out of the library: its deterministic actor as ONNX or TorchScript, with a
manifest that says what goes in and what comes out.

The exported graph maps one observation as the env gives it (``frames`` stacked frames, oldest
first; float32, shape (batch, obs_dim)) to the env's action (its bounds, float32, (batch,
act_dim)): the observation normaliser, the actor's deterministic output, the clip to [-1, 1] and
the map to the action bounds are folded in, so it computes what ``agent.predict(obs)`` does.
``manifest.json`` holds the observation layout (names, units, quantisation), the frames, the
action's meaning (joint order, stand pose, scale, limits), the control rate, the env's recipe and
the run it came from. :mod:`rewdecomp.bundle` runs a bundle without torch.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from rewdecomp.errors import ConfigError
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic

__all__ = ["FORMATS", "MANIFEST", "ExportedActor", "export_policy", "observation_layout"]

FORMATS = ("onnx", "torchscript")
MANIFEST = "manifest.json"
MODEL_FILES = {"onnx": "policy.onnx", "torchscript": "policy.ts"}
ONNX_OPSET = 17


class ExportedActor(nn.Module):
    """``agent.predict`` as a module: observations (n, obs_dim) -> env actions (n, act_dim)."""

    def __init__(self, agent: Any) -> None:
        super().__init__()
        self._agent = [agent]  # traced through its own method, which calls the network below
        net = getattr(agent, "actor", None) or getattr(agent, "policy", None)
        if not isinstance(net, nn.Module):
            raise ConfigError(f"{type(agent).__name__} has no actor or policy network to export")
        self.net = net  # so that tracing sees its parameters as the model's, not as constants
        self.register_buffer("low", torch.as_tensor(agent.act_low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(agent.act_high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        a = self._agent[0]._policy_actions(obs, None).clamp(-1.0, 1.0)
        return self.low + (a + 1.0) * 0.5 * (self.high - self.low)


def observation_layout(env: Any) -> list[dict[str, Any]]:
    """One frame's observation entries: name, unit and, where the sensor quantises, the
    quantum. From the env's own ``observation_layout()`` where it has one (AIDA), from the
    model for Gymnasium's MuJoCo envs, else plain indices."""
    base = env.unwrapped
    own = getattr(base, "observation_layout", None)
    if callable(own):
        return own()
    size = int(np.prod(base.observation_space.shape))
    model = getattr(base, "model", None)
    if model is not None and hasattr(base, "_exclude_current_positions_from_observation"):
        import mujoco

        def names(kind: str) -> list[str]:
            out = []
            for j in range(model.njnt):
                name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                width = {0: 7, 1: 4}.get(int(model.jnt_type[j]), 1) if kind == "qpos" else None
                width = width or {0: 6, 1: 3}.get(int(model.jnt_type[j]), 1)
                out += [name] if width == 1 else [f"{name}[{i}]" for i in range(width)]
            return out

        skip = 1 if base._exclude_current_positions_from_observation else 0
        qpos = [{"name": f"qpos.{n}", "unit": "rad or m"} for n in names("qpos")[skip:]]
        qvel = [{"name": f"qvel.{n}", "unit": "rad/s or m/s"} for n in names("qvel")]
        entries = qpos + qvel
        if len(entries) == size:
            return entries
    return [{"name": f"obs[{i}]", "unit": ""} for i in range(size)]


def action_meaning(agent: Any, env: Any) -> dict[str, Any]:
    """What the exported action is: its bounds and, for AIDA, the joints it commands."""
    base = env.unwrapped
    out: dict[str, Any] = {
        "size": int(agent.act_dim),
        "low": [float(x) for x in agent.act_low],
        "high": [float(x) for x in agent.act_high],
    }
    own = getattr(base, "action_layout", None)
    if callable(own):
        out.update(own())
    return out


def export_policy(
    checkpoint: str | os.PathLike[str],
    out: str | os.PathLike[str],
    fmt: Literal["onnx", "torchscript"] = "onnx",
) -> Path:
    """Write ``checkpoint``'s deterministic policy to ``out`` (a folder) as ``fmt`` with its
    manifest; returns the manifest's path."""
    from rewdecomp.training.agent import Agent

    if fmt not in FORMATS:
        raise ConfigError(f"format must be one of {FORMATS}, got {fmt!r}")
    checkpoint = Path(checkpoint)
    agent = Agent.load(checkpoint)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    actor = ExportedActor(agent).eval()
    example = torch.zeros(1, agent.obs_dim)
    model_path = out / MODEL_FILES[fmt]
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tracing's and the legacy exporter's notices
        if fmt == "torchscript":
            traced = torch.jit.trace(actor, example, check_trace=False)
            with atomic_file(model_path) as tmp:
                traced.save(str(tmp))
        else:
            with atomic_file(model_path) as tmp:
                torch.onnx.export(
                    actor,
                    (example,),
                    str(tmp),
                    input_names=["obs"],
                    output_names=["action"],
                    dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}},
                    opset_version=ONNX_OPSET,
                    dynamo=False,
                )
    manifest = build_manifest(agent, checkpoint, fmt, model_path)
    path = out / MANIFEST
    write_text_atomic(path, json.dumps(manifest, indent=2))
    return path


def _frames(agent: Any, env: Any) -> tuple[int, int]:
    """(frames the observation stacks, size of one frame)."""
    base = env.unwrapped
    inner = int(getattr(base, "frame_stack", 1) or 1)
    frames = inner * int(agent.config.frame_stack)
    return frames, agent.obs_dim // frames


def build_manifest(agent: Any, checkpoint: Path, fmt: str, model_path: Path) -> dict[str, Any]:
    env = agent.build_env()
    frames, frame_size = _frames(agent, env)
    base = env.unwrapped
    control_hz = base.metadata.get("render_fps") if hasattr(base, "dt") else None
    dt = getattr(base, "dt", None)
    manifest = {
        "format": "rewdecomp-policy",
        "version": 1,
        "model": model_path.name,
        "model_format": fmt,
        **({"onnx_opset": ONNX_OPSET} if fmt == "onnx" else {}),
        "input": {"name": "obs", "shape": ["batch", agent.obs_dim], "dtype": "float32"},
        "output": {"name": "action", "shape": ["batch", agent.act_dim], "dtype": "float32"},
        "observation": {
            "frames": frames,
            "frame_size": frame_size,
            "order": "oldest frame first; at an episode start every frame is the first observation",
            "layout": observation_layout(env),
            "normalisation": "folded into the model (running mean and variance of training)",
        },
        "action": action_meaning(agent, env),
        "control_hz": float(control_hz) if control_hz else (1.0 / dt if dt else None),
        "env": {
            "recipe": agent.env_recipe.to_dict() if agent.env_recipe else agent.env_id,
            "env_kwargs": agent.config.env_kwargs,
            "frame_stack_wrapper": int(agent.config.frame_stack),
        },
        "run": {
            "algo": agent.algo,
            "seed": agent.seed,
            "steps": agent.num_steps,
            "checkpoint": str(checkpoint),
            "checkpoint_sha256": _sha256(checkpoint),
            "components": list(agent.component_names),
            "versions": _versions(),
        },
        "model_sha256": _sha256(model_path),
    }
    env.close()
    return manifest


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _versions() -> dict[str, str]:
    import rewdecomp

    return {"rewdecomp": rewdecomp.__version__, "torch": torch.__version__}

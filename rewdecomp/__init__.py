"""rewdecomp: reinforcement learning with decomposed rewards.

The NumPy-only parts (:class:`Decomposition`, :class:`DynamicWeights`, the normalisers) import
without torch or gymnasium; the rest is imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from rewdecomp.decomposition import Component, Decomposition, DecompositionError
from rewdecomp.normalization import MinMaxNormalizer, minmax_normalize
from rewdecomp.weights import DynamicWeights, StaticWeights, priority_weights

__version__ = "0.2.0"

_LAZY = {
    "RewardVector": "rewdecomp.wrappers",
    "ScalarizeVectorReward": "rewdecomp.wrappers",
    "from_vector_reward": "rewdecomp.wrappers",
    "INFO_KEY": "rewdecomp.wrappers",
    "reward_vector": "rewdecomp.wrappers",
    "EnvRecipe": "rewdecomp.envs.recipe",
    "make": "rewdecomp.envs",
    "make_vec": "rewdecomp.envs",
    "register_decomposition": "rewdecomp.envs",
    "bundled_env_ids": "rewdecomp.envs",
    "component_names": "rewdecomp.envs",
    "step_reward_vectors": "rewdecomp.envs",
    "MultiHeadCritic": "rewdecomp.networks",
    "MultiHeadValue": "rewdecomp.networks",
    "td_targets": "rewdecomp.returns",
    "gae": "rewdecomp.returns",
}

__all__ = [
    "Component",
    "Decomposition",
    "DecompositionError",
    "DynamicWeights",
    "MinMaxNormalizer",
    "StaticWeights",
    "minmax_normalize",
    "priority_weights",
    *_LAZY,
]


#: The registered AIDA ids and their constructor settings: v0 is the paper's reward as written,
#: v1 the walking variant (docs/aida.md, "The walking variant"), v2 v1 with the paper's angles
#: read so that walking straight ahead scores most ("The straight-walking variant"), v3 v2 with a
#: walking gait's crouch free and flight costed ("The crouch-tolerant variant").
AIDA_VARIANTS: dict[str, dict[str, Any]] = {
    "rewdecomp/AidaWalk-v0": {},
    "rewdecomp/AidaWalk-v1": {
        "variant": "AidaWalk-v1",
        "step_reward": "velocity",
        "settle_time": 0.2,
        "carry_velocity": True,
    },
    "rewdecomp/AidaWalk-v2": {
        "variant": "AidaWalk-v2",
        "step_reward": "velocity",
        "settle_time": 0.2,
        "carry_velocity": True,
        "straight_terms": True,
    },
    "rewdecomp/AidaWalk-v3": {
        "variant": "AidaWalk-v3",
        "step_reward": "velocity",
        "settle_time": 0.2,
        "carry_velocity": True,
        "straight_terms": True,
        "height_free": 0.08,
        "flight_cost": 1.0,
    },
}


def _register_envs() -> None:
    """Register the AIDA ids with Gymnasium (skipped where gymnasium is absent)."""
    try:
        import gymnasium
    except ImportError:
        return
    import warnings

    # The AIDA ids are reward variants side by side, not releases: Gymnasium's "is out of date"
    # notice on making any but the newest would be wrong.
    warnings.filterwarnings(
        "ignore", message=r".*rewdecomp/AidaWalk-v\d is out of date", category=DeprecationWarning
    )
    for env_id, kwargs in AIDA_VARIANTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                env_id,
                entry_point="rewdecomp.envs.aida:AidaWalkEnv",
                disable_env_checker=True,
                kwargs=dict(kwargs),
            )


_register_envs()


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rewdecomp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

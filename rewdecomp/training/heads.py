"""What a learner's K critic or value heads learn from, and the weights m_k that mix them.

Every learner holds one :class:`Heads` (``agent.heads``) and asks it three things: the rewards a
transition gives each head (:meth:`Heads.rewards`), the range those rewards span
(:meth:`Heads.reward_bounds`) and the weights m_k now (:attr:`Heads.weights`, moved on by
:meth:`Heads.observe`).
"""

from __future__ import annotations

import numpy as np

from rewdecomp.decomposition import Decomposition
from rewdecomp.errors import ConfigError
from rewdecomp.normalization import minmax_normalize
from rewdecomp.training.config import BaseConfig
from rewdecomp.weights import DynamicWeights, StaticWeights


class Heads:
    """The heads of one learner (config ``heads``, ``reward_scale``, ``weights``).

    - ``heads="sum"``: one head on the summed reward (K = 1, m = [1]); ``"components"``: one
      head per reward component.
    - ``reward_scale="normalized"``: each component min-max normalised with its declared bounds
      before the heads see it (the paper's); ``"raw"``: as the env gives it.
    - ``weights="static"``: m_k = 1; ``"dynamic"``: the paper's :class:`DynamicWeights`, which
      watch all the components whatever the heads (they are logged with one head too).
    """

    def __init__(self, config: BaseConfig, decomposition: Decomposition, env_id: str):
        self.decomposition = decomposition
        self.summed = config.heads == "sum"
        self.normalized = config.reward_scale == "normalized"
        components = decomposition.names
        self.names: tuple[str, ...] = ("total",) if self.summed else components
        """One name per head: ``("total",)`` or the component names."""
        if self.normalized:
            norm = decomposition.normalizer()
            if not norm.declared.all():
                missing = [n for n, d in zip(components, norm.declared) if not d]
                raise ConfigError(
                    f"reward_scale='normalized' needs declared bounds (low, high) for every "
                    f"component; {missing} of {env_id} have none"
                )
            self._low, self._high = norm.low.copy(), norm.high.copy()
        if config.weights == "dynamic":
            self.scheduler: DynamicWeights | StaticWeights = DynamicWeights(
                len(components),
                period=config.weight_period,
                normalizer=decomposition.normalizer(),
                sigma=config.weight_sigma,
                names=components,
                sharpness=config.weight_sharpness,
            )
        else:
            self.scheduler = StaticWeights(len(components))

    def __len__(self) -> int:
        return len(self.names)

    @property
    def weights(self) -> np.ndarray:
        """The m_k the loss uses now, one per head ([1] with a single summed head)."""
        if self.summed:
            return np.ones(1)
        return self.scheduler.weights

    def observe(self, components: np.ndarray, done: bool | np.ndarray) -> bool:
        """Feed one step's component rewards (K,) or (n_envs, K) to the weights; True when
        m_k changed (:meth:`DynamicWeights.observe`)."""
        return self.scheduler.observe(components, done)

    def rewards(self, components: np.ndarray) -> np.ndarray:
        """Component rewards (..., K) as the heads see them: normalised if ``reward_scale`` says
        so, then (..., 1) summed (one head) or left per component."""
        if self.normalized:
            components = minmax_normalize(components, self._low, self._high)
        if self.summed:
            return components.sum(axis=-1, keepdims=True)
        return components

    def reward_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per head, the bounds of the rewards it learns from, in its scale: (0, 1) for each
        normalised component, else the declared bounds (NaN where a component has none); the one
        head of ``heads="sum"`` gets their sums. Shapes: (K,) and (K,)."""
        k = len(self.decomposition.names)
        if self.normalized:
            low, high = np.zeros(k), np.ones(k)
        else:
            norm = self.decomposition.normalizer()
            low, high = norm.low.astype(np.float64), norm.high.astype(np.float64)
        if self.summed:
            return low.sum(keepdims=True), high.sum(keepdims=True)
        return low, high

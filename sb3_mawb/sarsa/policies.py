"""The linear Q policy: a features extractor that owns the basis and its weights, and ``WaveletPolicy``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.common.utils import is_vectorized_observation

from sb3_mawb.adaptation.factory import make_adaptive_basis
from sb3_mawb.bases.base import Basis
from sb3_mawb.bases.factory import BASIS_KINDS, make_fixed_basis
from sb3_mawb.bases.scaling import ObservationScaler
from sb3_mawb.sarsa.kernels import greedy_random_ties, q_values


class BasisExtractor(BaseFeaturesExtractor):
    """Scales observations to the unit cube and holds the basis ``phi`` and the weights ``w`` of
    ``Q(s, a) = sum_i w[i, a] phi_i(s)`` (SPEC sections 1 and 5).

    ``features_dim`` is the initial number of basis functions; an adaptive basis grows past it, see
    :attr:`n_basis`. The basis and weights travel in ``state_dict()`` as extra state, so a saved model of any
    size loads exactly.

    :param observation_space: a one-dimensional ``Box``.
    :param n_actions: the number of discrete actions (set by the policy).
    :param basis: ``"fixed"`` (chapter 3).
    :param observation_bounds: ``(low, high)`` overriding the Box bounds, needed for infinite bounds.
    :param basis_kwargs: the family and its size, see :func:`sb3_mawb.bases.factory.make_fixed_basis`
        (``family``, ``order``, ``scale``, ``variant``, ``tail_energy``, ``multiresolution``, ``max_scale``,
        ``n_centres``, ``rbf_width``, ``n_tiles``, ``n_tilings``).
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        n_actions: int,
        basis: str = "fixed",
        observation_bounds: tuple[float | Sequence[float], float | Sequence[float]] | None = None,
        **basis_kwargs: Any,
    ) -> None:
        scaler = ObservationScaler(observation_space, observation_bounds)
        if basis not in BASIS_KINDS:
            raise ValueError(f"Unknown basis {basis!r}; valid values: {list(BASIS_KINDS)}.")
        if basis == "fixed":
            built = make_fixed_basis(scaler.n_dims, **basis_kwargs)
        else:
            built = make_adaptive_basis(scaler.n_dims, basis, **basis_kwargs)
        super().__init__(observation_space, features_dim=built.n_basis)
        self.scaler = scaler
        self.basis: Basis = built
        self.n_actions = int(n_actions)
        self.weights = np.zeros((built.capacity, self.n_actions))
        self._idx = np.empty(built.max_active, dtype=np.int64)
        self._val = np.empty(built.max_active, dtype=np.float64)
        self._q = np.empty(self.n_actions)

    @property
    def n_basis(self) -> int:
        """The current number of basis functions."""
        return self.basis.n_basis

    def q_values(self, observation: np.ndarray, where: str = "given to predict") -> np.ndarray:
        """``Q(s, a)`` for a batch of raw observations ``(n, D)`` (or one ``(D,)``): shape ``(n, n_actions)``."""
        obs = self.scaler.check(observation, where)
        states, _ = self.scaler.scale(obs)
        if self.basis.max_active > len(self._idx):  # an adaptive basis grew
            self._idx = np.empty(self.basis.max_active, dtype=np.int64)
            self._val = np.empty(self.basis.max_active, dtype=np.float64)
        out = np.empty((states.shape[0], self.n_actions))
        for row, s in enumerate(states):
            n = self.basis.active_into(s, self._idx, self._val)
            q_values(self.weights, self._idx, self._val, n, self._q)
            out[row] = self._q
        return out

    def forward(self, observations: th.Tensor) -> th.Tensor:
        """The dense feature vectors ``phi(s)`` of a batch, shape ``(n, capacity)`` (for inspection; the learner
        never calls torch)."""
        obs = self.scaler.check(observations.detach().cpu().numpy(), "given to the features extractor")
        states, _ = self.scaler.scale(obs)
        return th.as_tensor(self.basis.dense(states), dtype=th.float32)

    def get_extra_state(self) -> dict[str, Any]:
        """Weights and basis state as tensors and plain numbers (``torch.load(weights_only=True)`` reads them)."""
        state: dict[str, Any] = {"weights": th.from_numpy(self.weights.copy())}
        for key, value in self.basis.get_state().items():
            state[f"basis.{key}"] = th.from_numpy(np.array(value)) if isinstance(value, np.ndarray) else value
        return state

    def set_extra_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_extra_state` returned (the basis first: it may resize the weights)."""
        basis_state = {
            key[len("basis.") :]: value.numpy() if isinstance(value, th.Tensor) else value
            for key, value in state.items()
            if key.startswith("basis.")
        }
        self.basis.set_state(basis_state)
        weights = state["weights"].numpy().astype(np.float64)
        if weights.shape[1] != self.n_actions:
            raise ValueError(f"Saved weights are for {weights.shape[1]} actions, this policy has {self.n_actions}.")
        self.weights = weights.copy()
        self._idx = np.empty(self.basis.max_active, dtype=np.int64)
        self._val = np.empty(self.basis.max_active, dtype=np.float64)


class WaveletPolicy(BasePolicy):
    """Greedy / epsilon-greedy policy over a linear Q function on a (wavelet or comparison) basis.

    :param observation_space: a one-dimensional bounded ``Box`` (or pass ``observation_bounds``).
    :param action_space: ``Discrete(n)``.
    :param lr_schedule: unused (the learner steps the weights itself); kept for SB3's policy signature.
    :param features_extractor_class: the extractor that owns the basis (default :class:`BasisExtractor`).
    :param features_extractor_kwargs: its keywords, e.g. ``dict(basis="fixed", family="bspline", order=2,
        scale=2)``.
    :param epsilon: the exploration rate of non-deterministic ``predict`` (the algorithm keeps it in sync).
    :param normalize_images: unused (observations are scaled to the unit cube instead).
    """

    features_extractor: BasisExtractor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule | None = None,
        features_extractor_class: type[BasisExtractor] = BasisExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        epsilon: float = 0.05,
        normalize_images: bool = False,
    ) -> None:
        if not isinstance(action_space, spaces.Discrete):
            raise TypeError(
                f"AdaptiveLinearSarsa needs a Discrete action space, got {action_space!r}. "
                "Discretise continuous actions (e.g. a gymnasium.ActionWrapper mapping n choices to values)."
            )
        kwargs = dict(features_extractor_kwargs or {})
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=kwargs,
            normalize_images=normalize_images,
        )
        self.epsilon = float(epsilon)
        self.rng = np.random.default_rng()
        self.features_extractor = features_extractor_class(observation_space, n_actions=int(action_space.n), **kwargs)

    @property
    def n_basis(self) -> int:
        """The current number of basis functions."""
        return self.features_extractor.n_basis

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            features_extractor_class=self.features_extractor_class,
            features_extractor_kwargs=self.features_extractor_kwargs,
            epsilon=self.epsilon,
        )
        return data

    def q_values(self, observation: np.ndarray) -> np.ndarray:
        """``Q(s, a)`` for raw observations, shape ``(n, n_actions)``."""
        return self.features_extractor.q_values(observation)

    def _actions(self, q: np.ndarray, deterministic: bool) -> np.ndarray:
        """Greedy (lowest index on ties) when deterministic; else epsilon-greedy with random ties."""
        if deterministic:
            return np.argmax(q, axis=1)
        actions = np.empty(q.shape[0], dtype=np.int64)
        for row in range(q.shape[0]):
            u_explore, u_pick = self.rng.random(2)
            if u_explore < self.epsilon:
                actions[row] = min(int(u_pick * q.shape[1]), q.shape[1] - 1)
            else:
                actions[row] = greedy_random_ties(q[row], u_pick)
        return actions

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        """Actions for a batch of observations (SB3's torch path; :meth:`predict` avoids torch)."""
        return self._predict(obs, deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        q = self.q_values(observation.detach().cpu().numpy())  # type: ignore[union-attr]
        return th.as_tensor(self._actions(q, deterministic))

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Actions for one observation ``(D,)`` or a batch ``(n_envs, D)``, as SB3's ``predict`` (numpy only)."""
        if isinstance(observation, dict):
            raise TypeError("WaveletPolicy takes Box observations, not dicts; flatten them first.")
        obs = np.asarray(observation)
        vectorized = is_vectorized_observation(obs, self.observation_space)
        actions = self._actions(self.q_values(obs.reshape((-1, *self.observation_space.shape))), deterministic)
        if not vectorized:
            return actions.squeeze(axis=0), state
        return actions, state

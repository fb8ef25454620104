"""``AdaptiveLinearSarsa``: Sarsa(lambda) with a linear Q function on a wavelet or comparison basis."""

from __future__ import annotations

import io
import math
import pathlib
import sys
import time
import warnings
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm, maybe_make_env
from stable_baselines3.common.callbacks import BaseCallback, ConvertCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import FloatSchedule, safe_mean
from stable_baselines3.common.vec_env import VecNormalize, unwrap_vec_wrapper

from sb3_mawb.bases.active import ActiveSet
from sb3_mawb.bases.base import KERNEL_NONE, AdaptiveBasis, Basis
from sb3_mawb.bases.scaling import check_bounds, scale_into
from sb3_mawb.sarsa.exploration import DEFAULT_EXPLORATION, EpsilonSchedule
from sb3_mawb.sarsa.kernels import ACTION, ALPHA_MOVED, BOOTSTRAP, CLIPPED, END, FOUND, NOT_FINITE
from sb3_mawb.sarsa.policies import BasisExtractor, WaveletPolicy
from sb3_mawb.sarsa.sarsa_lambda import SarsaLambda
from sb3_mawb.sarsa.step_size import AUTO_START, DEFAULT_META_STEP, DEFAULT_TAU
from sb3_mawb.sarsa.validation import (
    Hyperparameter,
    check_action_space,
    check_hyperparameters,
    check_learn_arguments,
    check_load_keywords,
    check_policy_kwargs,
    check_saved_model,
    saved_data,
)

#: the way out when VecNormalize's clip_obs cannot be the basis' bounds
VEC_NORMALIZE_FIX = (
    "Use VecNormalize's default clip_obs=10.0 (any clip_obs in (0, 1e6]), or pass observation_bounds=(low, high) in "
    "features_extractor_kwargs."
)


SelfAdaptiveLinearSarsa = TypeVar("SelfAdaptiveLinearSarsa", bound="AdaptiveLinearSarsa")
#: uniforms drawn from the algorithm's RNG at a time (two per action choice)
UNIFORM_BLOCK = 4096
#: share of clipped observations (after this many steps) past which the learner warns once
CLIP_WARN_SHARE, CLIP_WARN_AFTER = 0.05, 1000
#: episodes that all end by truncation up to this many make the learner warn once, with gamma 1 or with a horizon
#: 1 / (1 - gamma) longer than an episode
GAMMA_WARN_EPISODES = 50


class EnvSlot:
    """One environment's part of the learner: the active functions of its s and s' (swapped after each step).

    :param basis: the basis the active sets list the functions of.
    """

    __slots__ = ("cur", "nxt")

    def __init__(self, basis: Basis) -> None:
        self.cur, self.nxt = ActiveSet(basis), ActiveSet(basis)


def record_basis_sizes(logger: Logger, basis: Basis) -> None:
    """Record ``train/<name>`` for every size the basis reports (:meth:`~sb3_mawb.bases.base.Basis.sizes`:
    ``n_basis``; for adaptive bases also per action, candidates, splits and conjunctions)."""
    for name, value in basis.sizes().items():
        logger.record(f"train/{name}", value)


class AdaptiveLinearSarsa(BaseAlgorithm):
    """Sarsa(lambda) with linear value-function approximation on a wavelet basis.

    M. Mitchley, "Adaptive Value Function Approximation in Reinforcement Learning using Wavelets", 2015
    (University of the Witwatersrand). Chapter 3 gives the fixed wavelet bases this learner runs on, section
    2.3.1 the Sarsa(lambda) update, and section 3.5.1 the defaults: lambda 0.9, epsilon 0.05, gamma 1, and
    alpha scaling by alpha bounds (Dabney & Barto 2012, https://doi.org/10.1609/aaai.v26i1.8313) from
    alpha0 = 1 (docs/ALGORITHMS.md section 5).

    :param policy: ``"WaveletPolicy"`` (alias ``"LinearPolicy"``) or a policy class.
    :param env: the environment or its registered id, or a VecEnv of several (``DummyVecEnv``, ``SubprocVecEnv``):
        one set of weights learns from every environment's transitions, each with its own episodes and traces.
    :param learning_rate: alpha0 for ``step_size="alpha_bounds"``, or the constant step size / schedule
        (a float or an SB3 schedule of the remaining progress) for ``step_size="constant"``; unused by ``"auto"``.
    :param step_size: ``"alpha_bounds"`` (one step size, lowered when a step would overshoot), ``"constant"``, or
        ``"auto"`` (a step size per function and action, starting at ``auto_step_start / ||phi(s)||^2`` (weighted
        by the basis' per-function shrink) and shrunk by Autostep's normaliser, unchanged by rescaling the features;
        docs/ALGORITHMS.md section 5). None (default): the basis' ``default_step_size``, ``"auto"`` on a basis
        that splits (AWR, MAWB), ``"alpha_bounds"`` on every other (docs/benchmarks/defaults.md, "The step size of
        a basis that splits").
    :param auto_step_start: the start of ``step_size="auto"``: a new (function, action) starts at
        ``auto_step_start / ||phi(s)||^2``, this share of the step that would move Q(s, a) by the whole TD error
        (default :data:`~sb3_mawb.sarsa.step_size.AUTO_START`).
    :param gamma: the discount factor. The default 0.999 was chosen on the benchmark of docs/benchmarks/defaults.md:
        SB3's 0.99 failed the 1,000-step room (the thesis' DiscontinuousRoom-v0), the thesis' 1 learned CartPole-v1
        more slowly. On a task whose episodes never terminate (only truncated by a time limit) the learner warns
        once when none of the first ``GAMMA_WARN_EPISODES`` episodes terminated and the horizon ``1 / (1 - gamma)``
        is longer than an episode: with gamma 1 the values have no fixed point, below 1 they head for the rewards
        summed over the horizon, which from 0 takes them far longer than the episodes (Pendulum-v1's 200 steps at
        gamma 0.999, docs/benchmarks/defaults.md).
    :param trace_decay: lambda of Sarsa(lambda).
    :param exploration_rate: epsilon of the epsilon-greedy policy: a constant in [0, 1] (the thesis' 0.05) or an
        :class:`~sb3_mawb.sarsa.exploration.EpsilonSchedule` over steps of experience (default: 1 down to 0.05
        over the first 5,000 steps, which explores on tasks of any reward sign). The attribute
        ``exploration_rate`` is the current epsilon, ``exploration_schedule`` the schedule.
    :param traces: ``"accumulating"`` (default) or ``"replacing"`` eligibility traces.
    :param trace_threshold: traces smaller than this in magnitude are dropped (they no longer move weights).
    :param stats_window_size: episodes averaged for ``rollout/ep_rew_mean``.
    :param tensorboard_log: the TensorBoard log folder (None: no TensorBoard).
    :param policy_kwargs: passed to the policy, e.g. ``dict(features_extractor_kwargs=dict(basis="fixed",
        family="bspline", order=2, scale=2))``.
    :param verbose: 0 silent, 1 training summaries.
    :param seed: seeds the algorithm's RNG (exploration, tie-breaking) and the environment.
    :param device: kept for SB3's signature; everything runs on the CPU in numpy/numba.
    :param _init_setup_model: build the policy now (False when loading).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "WaveletPolicy": WaveletPolicy,
        "LinearPolicy": WaveletPolicy,
    }
    policy: WaveletPolicy
    _sarsa: SarsaLambda
    # checked on every assignment, by the constructor, `load` and users alike (sb3_mawb.sarsa.validation)
    learning_rate = Hyperparameter()
    step_size = Hyperparameter()
    gamma = Hyperparameter()
    trace_decay = Hyperparameter()
    exploration_rate = Hyperparameter()
    auto_step_start = Hyperparameter()
    traces = Hyperparameter()
    trace_threshold = Hyperparameter()

    def __init__(
        self,
        policy: str | type[WaveletPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1.0,
        step_size: str | None = None,
        auto_step_start: float = AUTO_START,
        gamma: float = 0.999,
        trace_decay: float = 0.9,
        exploration_rate: float | EpsilonSchedule = DEFAULT_EXPLORATION,
        traces: str = "accumulating",
        trace_threshold: float = 1e-4,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: str = "cpu",
        _init_setup_model: bool = True,
    ) -> None:
        if not isinstance(exploration_rate, EpsilonSchedule):
            exploration_rate = EpsilonSchedule.constant(check_hyperparameters(dict(exploration_rate=exploration_rate))[
                "exploration_rate"
            ])  # fmt: skip
        check_hyperparameters(dict(
            learning_rate=learning_rate, step_size=step_size, gamma=gamma, trace_decay=trace_decay,
            auto_step_start=auto_step_start, traces=traces, trace_threshold=trace_threshold,
            stats_window_size=stats_window_size,
        ))  # fmt: skip
        check_policy_kwargs(self._get_policy_from_name(policy) if isinstance(policy, str) else policy, policy_kwargs)
        if env is not None:
            env = maybe_make_env(env, verbose)  # as the base class would, to check its actions first
            check_action_space(env.action_space)
        super().__init__(
            policy=policy,
            env=env,
            learning_rate=learning_rate,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            monitor_wrapper=True,
            seed=seed,
            supported_action_spaces=(spaces.Discrete,),
        )
        self.step_size = step_size
        self.auto_step_start = auto_step_start
        self.gamma = gamma
        self.trace_decay = trace_decay
        self.exploration_schedule = exploration_rate
        #: environment steps of the ``learn`` calls before the current one (the schedule's clock)
        self.exploration_steps = 0
        self.exploration_rate = exploration_rate(0)
        self.traces = traces
        self.trace_threshold = trace_threshold
        #: the step size as the Sarsa(lambda) object last returned it (alpha bounds only ever lower it): saved with
        #: the model and current after any stop of ``learn``
        self.alpha = float(FloatSchedule(learning_rate)(1.0))
        self.clipped_obs = 0
        #: episodes that ended by termination (not truncation): with gamma 1 and none, the values grow without bound
        self.terminations = 0
        #: per environment, the action chosen for the current state of its episode (None: the next learn starts them)
        self._next_action: list[int] | None = None
        #: the RNG of exploration and tie-breaking (None until the model is set up; a loaded model brings its own)
        self._rng: np.random.Generator | None = None
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        """Build the policy (its extractor holds the basis and the Sarsa(lambda) object), the RNG and the
        references the step uses."""
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self._adopt_vec_normalize_bounds()
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            epsilon=self.exploration_rate,
            **self.policy_kwargs,
        )
        self._hyperparameter_set("step_size")  # None: the basis' default; "auto": per-function step sizes
        self._fix_exploration()  # load's custom_objects may have set epsilon by hand
        self.policy.rng = np.random.default_rng(self.seed)
        if self._rng is None:  # a loaded model keeps the RNG state, uniforms and counters it was saved with
            self._rng = np.random.default_rng(self.seed)
            self._uniforms = self._rng.random(UNIFORM_BLOCK)
            self._u_pos = 0
            self._clip_steps = 0
            self._clip_warned = False
        if isinstance(self._next_action, (int, np.integer)):  # a file saved before parallel environments
            self._next_action = [int(self._next_action)]
        #: plain references for the step (torch's Module.__getattr__ is slow on the hot path)
        self._ext = self.extractor
        self._policy_attributes = self.policy.__dict__
        self._adaptive = self.basis if isinstance(self.basis, AdaptiveBasis) else None
        self._compiled = self.basis.kernel().kind != KERNEL_NONE
        self._envs: list[EnvSlot] = []
        self._no_callback = False

    def _hyperparameter_set(self, name: str) -> None:
        """Keep what follows from a hyperparameter in step once the model is built: a new ``learning_rate`` is a new
        schedule and restarts the live step size there, ``exploration_rate`` is also the policy's epsilon, and
        ``step_size="auto"`` needs per-function step sizes (None: the basis' default). Called after every checked
        assignment."""
        if getattr(self, "policy", None) is None:
            return
        if name == "learning_rate":
            self._setup_lr_schedule()
            self.alpha = float(self.lr_schedule(1.0))
        elif name == "exploration_rate":
            self._fix_exploration()
        elif name == "step_size" and self.step_size is None:  # the assignment comes back here with the default
            self.step_size = self.basis.default_step_size
        elif name == "step_size":
            self.extractor.keep_step_sizes(self.step_size == "auto")

    def _fix_exploration(self) -> None:
        """An epsilon set by hand (an assignment, ``load``'s ``custom_objects`` or keywords) that is not the
        schedule's value at this step replaces the schedule by that constant, so it is what ``learn`` uses; then it
        is the policy's epsilon too."""
        if self.exploration_rate != self.exploration_schedule(self.exploration_steps + self.num_timesteps):
            self.exploration_schedule = EpsilonSchedule.constant(self.exploration_rate)
        self.policy.epsilon = self.exploration_rate

    def _adopt_vec_normalize_bounds(self) -> None:
        """Under ``VecNormalize(norm_obs=True)`` the observations live in ``[-clip_obs, clip_obs]``, not in the Box:
        take those bounds (with one warning) unless the user gave ``observation_bounds``."""
        if self.env is None:
            return
        norm = unwrap_vec_wrapper(self.env, VecNormalize)
        if norm is None or not norm.norm_obs:
            return
        fe_kwargs = dict(self.policy_kwargs.get("features_extractor_kwargs") or {})
        if "observation_bounds" in fe_kwargs:
            return
        n_dims = int(np.prod(self.observation_space.shape or ()))
        clip = float(norm.clip_obs)
        check_bounds(np.full(n_dims, -clip), np.full(n_dims, clip), f"VecNormalize(clip_obs={clip})", VEC_NORMALIZE_FIX)
        fe_kwargs["observation_bounds"] = ([-clip] * n_dims, [clip] * n_dims)
        self.policy_kwargs = {**self.policy_kwargs, "features_extractor_kwargs": fe_kwargs}
        warnings.warn(
            f"The env is wrapped in VecNormalize(norm_obs=True): observations are normalised into [-{clip}, {clip}], "
            f"not the Box bounds, so the basis scales them with observation_bounds=([-{clip}]*{n_dims}, "
            f"[{clip}]*{n_dims}). Pass observation_bounds yourself to choose others.",
            UserWarning,
            stacklevel=3,
        )

    @property
    def extractor(self) -> BasisExtractor:
        """The policy's features extractor: the basis, the scaler and the Sarsa(lambda) object."""
        return self.policy.features_extractor

    @property
    def basis(self) -> Basis:
        """The basis (held by the policy's features extractor)."""
        return self.policy.features_extractor.basis

    def q_values(self, observation: np.ndarray) -> np.ndarray:
        """``Q(s, a)`` of raw observations ``(D,)`` or ``(n, D)``: shape ``(n, n_actions)``."""
        return self.policy.q_values(observation)

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(), "_envs", "_ext", "_policy_attributes", "_sarsa", "_adaptive",
            "_compiled", "_env_ids", "_actions", "_action_offset", "_constant", "_schedule", "_decay_end",
            "_no_callback",
        ]  # fmt: skip

    def _uniform_index(self) -> int:
        """The index in :attr:`_uniforms` of the next two unused uniforms in [0, 1) of the seeded RNG (drawn in
        blocks; the block and position are saved with the model); setting ``_u_pos`` past them marks them used."""
        if self._u_pos + 2 > UNIFORM_BLOCK:
            assert self._rng is not None
            self._uniforms = self._rng.random(UNIFORM_BLOCK)
            self._u_pos = 0
        return self._u_pos

    @property
    def _td_abs_sum(self) -> float:
        """The sum of ``|delta|`` since the logs last read it (``train/td_error``)."""
        return self.extractor.sarsa.td_abs_sum

    @property
    def _td_count(self) -> int:
        """The number of transitions learned since the logs last read :attr:`_td_abs_sum`."""
        return self.extractor.sarsa.td_count

    def _features(self, obs: np.ndarray, act: ActiveSet, where: str = "") -> None:
        """Scale one raw observation into ``act.s`` and find its active functions; refuse NaN/inf before anything
        changes (docs/ALGORITHMS.md section 1). ``where`` follows "at step N" in the error."""
        scaler = self._ext.scaler
        self._count_clipped(scale_into(obs, scaler.low, scaler.inv_range, act.s), obs, where)
        act.fill()

    def _count_clipped(self, clipped: int, obs: np.ndarray, where: str) -> None:
        """Count one scaled observation (``clipped``: 1 if it was clipped to the unit cube); -1 (not finite) raises
        the ValueError that names the value and dimension."""
        if clipped < 0:
            self._ext.scaler.check(obs, f"at step {self.num_timesteps}{where}")
        self.clipped_obs += clipped
        self._clip_steps += 1

    def _start_episode(self, k: int, obs: np.ndarray, where: str) -> None:
        """Features of the first state of environment ``k``'s episode and its action (its traces are clear)."""
        cur = self._envs[k].cur
        if not self._compiled:
            self._features(obs, cur, where)
        u = self._uniform_index()
        action, clipped = self._sarsa.first_action(obs, cur, self._uniforms, u)
        if self._compiled:
            self._count_clipped(clipped, obs, where)
        self._u_pos = u + 2
        self._next_action[k] = action  # type: ignore[index]

    def _transition(self, k: int, new_obs: np.ndarray, reward: float, done: bool, info: dict[str, Any]) -> None:
        """Learn from environment ``k``'s ``(s, a, r, s', a')`` (section 2.3.1): one call of the Sarsa(lambda)
        object finds the functions of s', chooses a' and updates the weights and traces, then the basis adapts
        (chapters 5-7) and the object applies the growth to the weights and every environment's traces. On a
        NaN/inf reward or observation, or a diverging update, a ValueError/FloatingPointError names the step before
        anything changes."""
        if not math.isfinite(reward):
            raise ValueError(
                f"The reward at step {self.num_timesteps} is {reward}; rewards must be finite. Nothing was updated: "
                "the model is as it was before this step and can be saved. Fix or clip the environment's rewards "
                "(e.g. a gymnasium RewardWrapper) and continue."
            )
        slot = self._envs[k]
        cur, nxt = slot.cur, slot.nxt
        obs, mode, where = new_obs, BOOTSTRAP, ""
        if done:
            if not np.all(np.isfinite(new_obs)):  # the reset observation: refuse it before any update
                self._ext.scaler.check(new_obs, f"at step {self.num_timesteps} (after the reset)")
            mode = END
            if info.get("TimeLimit.truncated", False) and "terminal_observation" in info:
                obs, mode, where = np.asarray(info["terminal_observation"]), BOOTSTRAP | END, " (terminal)"
            else:
                self.terminations += 1
        bootstrap = mode & BOOTSTRAP
        u = 0
        if bootstrap:
            if not self._compiled:
                self._features(obs, nxt, where)
                mode |= FOUND
            u = self._u_pos
            if u + 2 > UNIFORM_BLOCK:
                u = self._uniform_index()
        a0 = self._next_action[k]  # type: ignore[index]
        result = self._sarsa.step(obs, cur, a0, reward, mode, self._uniforms, u)
        if result < 0:
            if result == NOT_FINITE:
                self._count_clipped(-1, obs, where)
            raise FloatingPointError(
                f"The Sarsa update diverged at step {self.num_timesteps} (TD error {self._sarsa.delta}, step size "
                f"{self._sarsa.step_alpha}): learning stopped with the last finite weights. Likely causes: a constant "
                "learning_rate too large for this basis (use step_size='alpha_bounds'), or observations far outside "
                "observation_bounds."
            )
        if bootstrap:
            self._u_pos = u + 2
            if self._compiled:
                self.clipped_obs += result & CLIPPED
                self._clip_steps += 1
        if result & ALPHA_MOVED:
            self.alpha = self._sarsa.alpha
        basis = self._adaptive
        if basis is not None and basis.adapting:
            growth = basis.adapt(cur.s, cur.query, cur.idx, cur.val, cur.own, cur.n, a0, self._sarsa.delta)
            if growth:
                self._sarsa.apply(growth, basis.capacity, basis.shrink)
                for other in self._envs:
                    if other is not slot:
                        other.cur.fill()  # its current state must list the new functions (its action stands)
                if bootstrap and not done:
                    nxt.fill()  # a1 stands (Q(s', .) is unchanged by growth); s' must list the new functions
        if done:
            self._episode_num += 1
            self._check_clipping()
            self._check_discount(int(info.get("episode", {}).get("l", 0)))
            self._start_episode(k, new_obs, " (after the reset)")
        else:
            slot.cur, slot.nxt = nxt, cur
            self._next_action[k] = result // ACTION  # type: ignore[index]

    def _check_clipping(self) -> None:
        """Warn once when more than ``CLIP_WARN_SHARE`` of the observations were clipped to the unit cube."""
        if self._clip_warned or self._clip_steps < CLIP_WARN_AFTER:
            return
        share = self.clipped_obs / self._clip_steps
        if share > CLIP_WARN_SHARE:
            self._clip_warned = True
            warnings.warn(
                f"{100 * share:.0f}% of the observations so far fell outside the bounds the basis scales with "
                f"(low {self._ext.scaler.low.tolist()}, high {self._ext.scaler.high.tolist()}) and were clipped "
                "(train/clipped_obs); the value function cannot tell them apart. Pass observation_bounds=(low, high) "
                "covering the observations in features_extractor_kwargs.",
                RuntimeWarning,
                stacklevel=2,
            )

    def _check_discount(self, length: int) -> None:
        """Warn once, at episode ``GAMMA_WARN_EPISODES``, when no episode has terminated (the task looks like one
        without termination, every episode truncated by a time limit) and the discount's horizon ``1 / (1 - gamma)``
        is longer than the episodes: at gamma 1 the values have no fixed point (section 2.3.1); below 1 they head
        for the rewards summed over the horizon, ``1 / (1 - gamma)`` times the reward, and from Q = 0 they get there
        only after many times the horizon, while the greedy policy follows how often each action was tried rather
        than what it earns.

        :param length: the steps of the episode that just ended (the Monitor's ``info["episode"]["l"]``; 0 when
            no Monitor reports it: then only gamma 1 warns).
        """
        if self.terminations or self._episode_num != GAMMA_WARN_EPISODES:
            return
        if self.gamma == 1.0:
            problem = "on a task without termination the undiscounted values grow without bound"
        elif 0 < length * (1.0 + 1e-9) < 1.0 / (1.0 - self.gamma):  # a horizon of exactly an episode passes
            horizon = 1.0 / (1.0 - self.gamma)
            problem = (
                f"the horizon 1 / (1 - gamma) = {horizon:,.0f} steps is {horizon / length:,.1f} times the episodes' "
                f"{length}, and the values, which head for the rewards summed over the horizon, get there from 0 "
                "only after many times that many steps"
            )
        else:
            return
        fix = (
            f"a gamma whose horizon is shorter than an episode, e.g. half of it, 1 - 2 / {length} = "
            f"{1.0 - 2.0 / length:g}"
            if length
            else "gamma < 1"
        )
        warnings.warn(
            f"gamma is {self.gamma:g} and none of the first {GAMMA_WARN_EPISODES} episodes terminated (all were "
            f"truncated by a time limit): {problem}. Pass {fix} unless the task does terminate.",
            RuntimeWarning,
            stacklevel=3,
        )

    def _setup_episodes(self, reset_num_timesteps: bool) -> None:
        """Give the Sarsa(lambda) object this run's hyperparameters and one trace store and pair of active sets per
        environment; start every episode afresh (``reset_num_timesteps`` or another number of environments), or
        continue the ones in progress."""
        assert self.env is not None
        n_envs = self.env.num_envs
        self._sarsa = sarsa = self._ext.sarsa
        self._schedule = self.exploration_schedule
        self._decay_end = self._schedule.n_steps - self.exploration_steps
        self.exploration_rate = self._schedule(self.exploration_steps + self.num_timesteps)
        sarsa.configure(
            self.gamma, self.trace_decay, self.trace_threshold, self.traces == "replacing", self.step_size, self.alpha,
            self.exploration_rate, DEFAULT_META_STEP, DEFAULT_TAU, self.auto_step_start,
        )  # fmt: skip
        sarsa.set_n_envs(n_envs)
        self._envs = [EnvSlot(self.basis) for _ in range(n_envs)]
        sarsa.attach([active for slot in self._envs for active in (slot.cur, slot.nxt)])
        self._env_ids = range(n_envs)
        self._actions = np.zeros(n_envs, dtype=np.int64)
        self._action_offset = int(self.action_space.start)  # type: ignore[attr-defined]
        self._constant = self.step_size == "constant"
        self.policy.epsilon = self.exploration_rate
        if reset_num_timesteps or self._next_action is None or len(self._next_action) != n_envs:
            for traces in sarsa.trace_sets:
                traces.clear()
            self._next_action = [0] * n_envs
            for k in range(n_envs):
                self._start_episode(k, self._last_obs[k], " (the start of learn)")  # type: ignore[index]
        else:
            for k in range(n_envs):
                self._features(self._last_obs[k], self._envs[k].cur, " (the start of learn)")  # type: ignore[index]

    def _do_one_step(self, callback: BaseCallback, log_interval: int | None) -> bool:
        """Step every environment with its current action, learn each environment's transition in environment
        order (:meth:`_transition`), then run the callbacks' ``on_step`` (with ``new_obs``, ``rewards``, ``dones``,
        ``infos``, ``actions`` in ``locals``); ``on_rollout_end``/``on_rollout_start`` fire around a step where an
        episode ends. Return False when a callback stops training."""
        assert self.env is not None
        actions, next_action, offset = self._actions, self._next_action, self._action_offset
        for k in self._env_ids:
            actions[k] = next_action[k] + offset  # type: ignore[index]
        new_obs, rewards, dones, infos = self.env.step(actions)
        self.num_timesteps += len(actions)
        if self.num_timesteps <= self._decay_end:  # epsilon follows its schedule (sb3_mawb.sarsa.exploration)
            epsilon = self._schedule(self.exploration_steps + self.num_timesteps)
            # what assigning the checked attribute does, without checking a value the schedule made: the
            # attribute, the policy's epsilon (torch's Module.__setattr__ is slow on the hot path) and the step's
            self.__dict__["exploration_rate"] = self._policy_attributes["epsilon"] = self._sarsa.epsilon = epsilon
        if self._constant:
            self._sarsa.alpha = self.alpha = float(self.lr_schedule(self._current_progress_remaining))
        episodes = self._episode_num
        for k in self._env_ids:
            try:
                self._transition(k, new_obs[k], float(rewards[k]), bool(dones[k]), infos[k])  # type: ignore[index]
            except BaseException:
                self._last_obs[:k] = new_obs[:k]  # type: ignore[index,assignment]  # the envs before k go on from s'
                raise
        self._last_obs = new_obs  # type: ignore[assignment]
        self._current_progress_remaining = 1.0 - self.num_timesteps / self._total_timesteps
        ended = self._episode_num > episodes
        if ended:
            self._update_info_buffer(infos, dones)
            callback.on_rollout_end()
        if not self._no_callback:
            callback.update_locals(
                {"new_obs": new_obs, "rewards": rewards, "dones": dones, "infos": infos, "actions": actions}
            )
            if not callback.on_step():
                return False
        if ended:
            if log_interval is not None and self._episode_num // log_interval > episodes // log_interval:
                self.dump_logs()
            callback.on_rollout_start()
        return True

    def learn(
        self: SelfAdaptiveLinearSarsa,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfAdaptiveLinearSarsa:
        """Run Sarsa(lambda) for ``total_timesteps`` environment steps (section 2.3.1, docs/ALGORITHMS.md section 5),
        one :meth:`_do_one_step` at a time.

        Episodes in progress when ``learn`` stops (a callback returning False, an error, an interrupt, the step
        budget) are continued by the next ``learn(..., reset_num_timesteps=False)``, also after ``save``/``load``.

        :param total_timesteps: environment steps to train for (summed over the environments).
        :param callback: SB3 callback(s).
        :param log_interval: write logs every this many episodes.
        :param tb_log_name: the TensorBoard run name (None: the basis' rl-zoo3 name, e.g. ``mawb_sarsa``).
        :param reset_num_timesteps: start counting (and the environment) afresh.
        :param progress_bar: show a tqdm/rich progress bar.
        """
        total_timesteps = check_learn_arguments(self, total_timesteps, log_interval, reset_num_timesteps, progress_bar)
        if reset_num_timesteps:
            self.exploration_steps += self.num_timesteps
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name or self.extractor.run_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        # no callback given: SB3's stand-in (ConvertCallback of None) does nothing per step, so the loop skips it
        self._no_callback = type(callback) is ConvertCallback and callback.callback is None
        self._setup_episodes(reset_num_timesteps)
        callback.on_rollout_start()
        while self.num_timesteps < total_timesteps and self._do_one_step(callback, log_interval):
            pass
        callback.on_training_end()
        return self

    def dump_logs(self) -> None:
        """Write ``rollout/``, ``time/`` and ``train/`` (the basis' sizes, alpha and SB3's learning_rate, n_updates,
        td_error, clipped_obs) to the logger."""
        assert self.ep_info_buffer is not None
        time_elapsed = max((time.time_ns() - self.start_time) / 1e9, sys.float_info.epsilon)
        fps = int((self.num_timesteps - self._num_timesteps_at_start) / time_elapsed)
        self.logger.record("time/episodes", self._episode_num, exclude="tensorboard")
        if len(self.ep_info_buffer) > 0 and len(self.ep_info_buffer[0]) > 0:
            self.logger.record("rollout/ep_rew_mean", safe_mean([ep["r"] for ep in self.ep_info_buffer]))
            self.logger.record("rollout/ep_len_mean", safe_mean([ep["l"] for ep in self.ep_info_buffer]))
        self.logger.record("time/fps", fps)
        self.logger.record("time/time_elapsed", int(time_elapsed), exclude="tensorboard")
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        record_basis_sizes(self.logger, self.basis)
        self.logger.record("train/alpha", self.alpha)
        self.logger.record("train/learning_rate", self.alpha)  # SB3's key for the step size
        self.logger.record("train/n_updates", self.num_timesteps, exclude="tensorboard")  # one per transition
        if self._td_count:
            self.logger.record("train/td_error", self._td_abs_sum / self._td_count)
        self.logger.record("train/clipped_obs", self.clipped_obs)
        self._sarsa.reset_td_sums()
        self.logger.dump(step=self.num_timesteps)

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfAdaptiveLinearSarsa],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfAdaptiveLinearSarsa:
        """SB3's ``load``; a file of another algorithm, a hyperparameter out of range (saved, in ``custom_objects`` or
        a keyword), an unknown keyword, or weights that do not fit this model are refused with the error that says
        why, before anything is built.

        (SB3 retries a ValueError of ``set_parameters`` as an old DQN file and would report ``KeyError:
        'policy.optimizer'`` instead.)
        """
        data = saved_data(path, custom_objects)
        check_saved_model(data, WaveletPolicy, cls.__name__)
        check_load_keywords(data, custom_objects, cls.__init__, kwargs)
        try:
            return super().load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
        except KeyError as err:
            if isinstance(err.__context__, ValueError):
                raise err.__context__ from None
            raise

    def set_parameters(
        self,
        load_path_or_dict: str | pathlib.Path | io.BufferedIOBase | dict[str, Any],
        exact_match: bool = True,
        device: th.device | str = "auto",
    ) -> None:
        """SB3's ``set_parameters``; a file saved by another algorithm is refused naming it, the model unchanged.

        :param load_path_or_dict: a zip written by :meth:`save`, or the dict :meth:`get_parameters` returns.
        :param exact_match: every saved module must be given.
        :param device: kept for SB3's signature.
        """
        if not isinstance(load_path_or_dict, dict):
            check_saved_model(saved_data(load_path_or_dict, None), WaveletPolicy, type(self).__name__)
        super().set_parameters(load_path_or_dict, exact_match, device)  # type: ignore[arg-type]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy"], []


__all__ = ["AdaptiveLinearSarsa"]

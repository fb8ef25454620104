"""``AdaptiveLinearSarsa``: Sarsa(lambda) with a linear Q function on a wavelet or comparison basis."""

from __future__ import annotations

import sys
import time
from typing import Any, ClassVar, TypeVar

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import FloatSchedule, safe_mean

from sb3_mawb.bases.scaling import scale_into
from sb3_mawb.sarsa.kernels import (
    P_ALPHA_BOUNDS,
    P_GAMMA,
    P_LAMBDA,
    P_REPLACING,
    P_TRACE_THRESHOLD,
    TraceStore,
    sarsa_step,
    select_action,
)
from sb3_mawb.sarsa.policies import BasisExtractor, WaveletPolicy

SelfAdaptiveLinearSarsa = TypeVar("SelfAdaptiveLinearSarsa", bound="AdaptiveLinearSarsa")

STEP_SIZES = ("alpha_bounds", "constant")
TRACE_KINDS = ("accumulating", "replacing")
#: uniforms drawn from the algorithm's RNG at a time (two per action choice)
UNIFORM_BLOCK = 4096


class _StepState:
    """The per-step working memory: the current (0) and next (1) state's scaled values and active functions."""

    def __init__(self, max_active: int, n_actions: int, n_dims: int, rng: np.random.Generator) -> None:
        self.s0 = np.empty(n_dims, dtype=np.float64)
        self.s1 = np.empty(n_dims, dtype=np.float64)
        self.idx0 = np.empty(max_active, dtype=np.int64)
        self.val0 = np.empty(max_active, dtype=np.float64)
        self.idx1 = np.empty(max_active, dtype=np.int64)
        self.val1 = np.empty(max_active, dtype=np.float64)
        self.n0 = 0
        self.action = 0
        self.q = np.empty(n_actions, dtype=np.float64)
        self.rng = rng
        self.uniforms = rng.random(UNIFORM_BLOCK)
        self.u_pos = 0

    def swap(self, n1: int) -> None:
        """Make the next state the current one."""
        self.s0, self.s1 = self.s1, self.s0
        self.idx0, self.idx1 = self.idx1, self.idx0
        self.val0, self.val1 = self.val1, self.val0
        self.n0 = n1

    def grow(self, max_active: int) -> None:
        """Enlarge the active-function buffers (an adaptive basis can have more functions active at a state)."""
        for name in ("idx0", "val0", "idx1", "val1"):
            old = getattr(self, name)
            new = np.empty(max_active, dtype=old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def two_uniforms(self) -> tuple[float, float]:
        """Two uniforms in [0, 1) from the seeded RNG."""
        if self.u_pos + 2 > UNIFORM_BLOCK:
            self.uniforms = self.rng.random(UNIFORM_BLOCK)
            self.u_pos = 0
        p = self.u_pos
        self.u_pos = p + 2
        return self.uniforms[p], self.uniforms[p + 1]


class AdaptiveLinearSarsa(BaseAlgorithm):
    """Sarsa(lambda) with linear value-function approximation on a wavelet basis.

    M. Mitchley, "Adaptive Value Function Approximation in Reinforcement Learning using Wavelets", 2015
    (University of the Witwatersrand). Chapter 3 gives the fixed wavelet bases this learner runs on, section
    2.3.1 the Sarsa(lambda) update, and section 3.5.1 the defaults: lambda 0.9, epsilon 0.05, gamma 1, and
    alpha scaling by alpha bounds (Dabney & Barto 2012, https://doi.org/10.1609/aaai.v26i1.8313) from
    alpha0 = 1 (SPEC section 5).

    :param policy: ``"WaveletPolicy"`` (alias ``"LinearPolicy"``) or a policy class.
    :param env: the environment or its registered id; one environment (``n_envs = 1``).
    :param learning_rate: alpha0 for ``step_size="alpha_bounds"``, or the constant step size / schedule
        (a float or an SB3 schedule of the remaining progress) for ``step_size="constant"``.
    :param step_size: ``"alpha_bounds"`` (default) or ``"constant"``.
    :param gamma: the discount factor.
    :param trace_decay: lambda of Sarsa(lambda).
    :param exploration_rate: epsilon of the epsilon-greedy policy.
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

    def __init__(
        self,
        policy: str | type[WaveletPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1.0,
        step_size: str = "alpha_bounds",
        gamma: float = 1.0,
        trace_decay: float = 0.9,
        exploration_rate: float = 0.05,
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
        if step_size not in STEP_SIZES:
            raise ValueError(f"step_size must be one of {STEP_SIZES}, got {step_size!r}.")
        if traces not in TRACE_KINDS:
            raise ValueError(f"traces must be one of {TRACE_KINDS}, got {traces!r}.")
        for name, value in (
            ("gamma", gamma),
            ("trace_decay", trace_decay),
            ("exploration_rate", exploration_rate),
        ):
            if not 0.0 <= float(value) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}.")
        super().__init__(
            policy=policy,
            env=env,
            learning_rate=learning_rate,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=False,
            monitor_wrapper=True,
            seed=seed,
        )
        self.step_size = step_size
        self.gamma = float(gamma)
        self.trace_decay = float(trace_decay)
        self.exploration_rate = float(exploration_rate)
        self.traces = traces
        self.trace_threshold = float(trace_threshold)
        #: the current step size (alpha bounds only ever lower it)
        self.alpha = float(FloatSchedule(learning_rate)(1.0))
        self.clipped_obs = 0
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        """Build the policy (and its basis), the traces and the per-step memory."""
        if not isinstance(self.action_space, spaces.Discrete):
            raise TypeError(
                f"AdaptiveLinearSarsa needs a Discrete action space, got {self.action_space!r}. "
                "Discretise continuous actions (e.g. a gymnasium.ActionWrapper mapping n choices to values)."
            )
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            epsilon=self.exploration_rate,
            **self.policy_kwargs,
        )
        self.policy.rng = np.random.default_rng(self.seed)
        self._rng = np.random.default_rng(self.seed)
        self._alpha = np.array([self.alpha])
        self._params = np.zeros(5)
        self._ext: BasisExtractor | None = None
        self._traces: TraceStore | None = None
        self._step: _StepState | None = None
        self._td_abs_sum = 0.0
        self._td_count = 0

    @property
    def extractor(self) -> BasisExtractor:
        """The policy's features extractor: the basis and the weights."""
        return self.policy.features_extractor

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_traces", "_step", "_alpha", "_params", "_rng", "_ext"]

    def _prepare_step_state(self) -> None:
        """(Re)build traces and working memory sized for the current basis."""
        ext = self.extractor
        self._ext = ext  # a plain reference: torch's Module.__getattr__ is slow on the hot path
        self._traces = TraceStore(ext.basis.capacity, ext.n_actions)
        self._step = _StepState(ext.basis.max_active, ext.n_actions, ext.scaler.n_dims, self._rng)
        self._params[P_GAMMA] = self.gamma
        self._params[P_LAMBDA] = self.trace_decay
        self._params[P_TRACE_THRESHOLD] = self.trace_threshold
        self._params[P_REPLACING] = float(self.traces == "replacing")
        self._params[P_ALPHA_BOUNDS] = float(self.step_size == "alpha_bounds")
        self._alpha[0] = self.alpha
        self.policy.epsilon = self.exploration_rate

    def _features(self, obs: np.ndarray, s: np.ndarray, idx: np.ndarray, val: np.ndarray) -> int:
        """Scale one raw observation into ``s`` and write its active functions; reject NaN/inf before anything
        changes (SPEC section 1)."""
        ext = self._ext
        clipped = scale_into(obs, ext.scaler.low, ext.scaler.inv_range, s)
        if clipped < 0:
            ext.scaler.check(obs, f"at step {self.num_timesteps}")  # raises, naming the value and dimension
        self.clipped_obs += clipped
        return ext.basis.active_into(s, idx, val)

    def _select(self, idx: np.ndarray, val: np.ndarray, n: int) -> int:
        u_explore, u_pick = self._step.two_uniforms()
        return select_action(self._ext.weights, idx, val, n, self.exploration_rate, u_explore, u_pick, self._step.q)

    def _update(self, reward: float, n1: int, a1: int, bootstrap: bool, end_episode: bool) -> int:
        """The Sarsa(lambda) update of the current transition, then adaptation; return the (refreshed) count of
        functions active at s'."""
        ext = self._ext
        st = self._step
        tr = self._traces
        delta = sarsa_step(
            ext.weights, ext.basis.shrink, tr.ids, tr.actions, tr.values, tr.pos, tr.count, self._params,
            self._alpha, st.idx0, st.val0, st.n0, st.action, reward, st.idx1, st.val1, n1, a1, bootstrap,
            end_episode,
        )  # fmt: skip
        self._td_abs_sum += abs(delta)
        self._td_count += 1
        basis = ext.basis
        if basis.adaptive and basis.adapting:
            # chapters 5-7: the measures read this step's TD error at s; the basis may grow (weights reallocated)
            version = basis.version
            ext.weights = basis.adapt(st.s0, st.idx0, st.val0, st.n0, delta, ext.weights, tr)
            if basis.version != version:
                if basis.max_active > len(st.idx0):
                    st.grow(basis.max_active)
                if bootstrap and not end_episode:
                    # s' was evaluated before the change; Q(s', .) is unchanged by a split or a zero-weight
                    # conjunction, so a1 stands, but its active set must name the current functions
                    n1 = basis.active_into(st.s1, st.idx1, st.val1)
        return n1

    def learn(
        self: SelfAdaptiveLinearSarsa,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "AdaptiveLinearSarsa",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfAdaptiveLinearSarsa:
        """Run Sarsa(lambda) for ``total_timesteps`` environment steps (section 2.3.1, SPEC section 5).

        :param total_timesteps: environment steps to train for.
        :param callback: SB3 callback(s), called after every step with ``dones``, ``infos``, ``rewards`` and
            ``new_obs`` in ``locals``.
        :param log_interval: write logs every this many episodes.
        :param tb_log_name: the TensorBoard run name.
        :param reset_num_timesteps: start counting (and the environment) afresh.
        :param progress_bar: show a tqdm/rich progress bar.
        """
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        assert self.env is not None
        env = self.env
        self._prepare_step_state()
        st = self._step
        constant = self.step_size == "constant"
        # The run starts a new episode: traces are zero, the first action comes from the policy.
        st.n0 = self._features(self._last_obs[0], st.s0, st.idx0, st.val0)
        st.action = self._select(st.idx0, st.val0, st.n0)
        actions = np.zeros(1, dtype=np.int64)
        while self.num_timesteps < total_timesteps:
            actions[0] = st.action
            new_obs, rewards, dones, infos = env.step(actions)
            self.num_timesteps += 1
            callback.update_locals(locals())
            if not callback.on_step():
                self._last_obs = new_obs
                break
            self._update_info_buffer(infos, dones)
            if constant:
                self._alpha[0] = self.lr_schedule(self._current_progress_remaining)
            reward = float(rewards[0])
            if dones[0]:
                info = infos[0]
                if not np.all(np.isfinite(new_obs[0])):  # the reset observation: refuse it before any update
                    self._ext.scaler.check(new_obs[0], f"at step {self.num_timesteps} (after the reset)")
                if info.get("TimeLimit.truncated", False) and "terminal_observation" in info:
                    n1 = self._features(np.asarray(info["terminal_observation"]), st.s1, st.idx1, st.val1)
                    a1 = self._select(st.idx1, st.val1, n1)
                    self._update(reward, n1, a1, True, True)
                else:
                    self._update(reward, 0, 0, False, True)
                self._episode_num += 1
                st.n0 = self._features(new_obs[0], st.s0, st.idx0, st.val0)
                st.action = self._select(st.idx0, st.val0, st.n0)
                if log_interval is not None and self._episode_num % log_interval == 0:
                    self.dump_logs()
            else:
                n1 = self._features(new_obs[0], st.s1, st.idx1, st.val1)
                a1 = self._select(st.idx1, st.val1, n1)
                n1 = self._update(reward, n1, a1, True, False)
                st.swap(n1)
                st.action = a1
            self._last_obs = new_obs
            self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
        self.alpha = float(self._alpha[0])
        callback.on_training_end()
        return self

    def dump_logs(self) -> None:
        """Write ``rollout/``, ``time/`` and ``train/`` (n_basis, alpha, td_error, clipped_obs) to the logger."""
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
        self.logger.record("train/n_basis", self.extractor.n_basis)
        self.logger.record("train/alpha", float(self._alpha[0]))
        if self._td_count:
            self.logger.record("train/td_error", self._td_abs_sum / self._td_count)
        self.logger.record("train/clipped_obs", self.clipped_obs)
        basis = self.extractor.basis
        if basis.adaptive:
            self.logger.record("train/n_candidates", basis.n_candidates)
            self.logger.record("train/splits", basis.n_splits)
            self.logger.record("train/conjunctions", basis.n_conjunctions)
        self._td_abs_sum = 0.0
        self._td_count = 0
        self.logger.dump(step=self.num_timesteps)

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy"], []


__all__ = ["AdaptiveLinearSarsa"]

"""Callbacks: the adaptive phase then freeze (section 5.4's protocol), basis pictures and sizes, per-episode records."""

from __future__ import annotations

import functools
import time
import warnings
from typing import TYPE_CHECKING, cast

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import TensorBoardOutputFormat

from sb3_mawb.bases.base import AdaptiveBasis
from sb3_mawb.sarsa.sarsa import record_basis_sizes

if TYPE_CHECKING:
    from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

#: the adaptive phase of ``AdaptationSchedule()`` with no limit given: steps, which mean the same on a task whose
#: first episodes last 10 steps and on one whose last 1,000 (docs/benchmarks/defaults.md)
ADAPTIVE_STEPS = 10_000


class AdaptationSchedule(BaseCallback):
    """Adapt the basis for ``n_episodes`` episodes or ``n_timesteps`` steps of training, then freeze it.

    When the model logs to TensorBoard, each freeze also records a picture of the basis (``basis/figure``).

    The thesis adapts for 20 episodes and then learns the weights on the frozen basis for 80 more (sections 5.4,
    6.4, 7.4; docs/ALGORITHMS.md section 11). Freezing calls ``basis.freeze()``: no measures, splits or conjunctions
    any more, while Sarsa keeps updating the weights. Counting starts when training starts; :meth:`reenable` starts
    a new adaptive phase of
    the same length from the current moment. Whichever limit is reached first freezes; a fixed basis is left alone.

    With no limit given it adapts for :data:`ADAPTIVE_STEPS` steps; the thesis' protocol is ``n_episodes=20``.

    :param n_episodes: episodes of adaptation (None: no episode limit).
    :param n_timesteps: timesteps of adaptation (None: no timestep limit; :data:`ADAPTIVE_STEPS` when
        ``n_episodes`` is None too).
    :param verbose: 1 prints a line when the basis freezes.
    """

    def __init__(self, n_episodes: int | None = None, n_timesteps: int | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        if n_episodes is None and n_timesteps is None:
            n_timesteps = ADAPTIVE_STEPS
        for name, value in (("n_episodes", n_episodes), ("n_timesteps", n_timesteps)):
            if value is not None and value < 0:
                raise ValueError(f"{name} must be >= 0 or None, got {value}.")
        self.n_episodes = n_episodes
        self.n_timesteps = n_timesteps
        self.episodes = 0
        self.timesteps = 0
        self.frozen = False

    #: the model's basis if it adapts (None: a fixed basis, left alone)
    basis: AdaptiveBasis | None = None

    def _init_callback(self) -> None:
        basis = self.model.basis  # type: ignore[attr-defined]
        self.basis = basis if isinstance(basis, AdaptiveBasis) else None

    def _on_training_start(self) -> None:
        if self.basis is not None and not self.frozen:
            self.basis.unfreeze()
            self._check()

    def reenable(self) -> None:
        """Start a new adaptive phase (same lengths) from now."""
        self.episodes = 0
        self.timesteps = 0
        self.frozen = False
        if self.basis is not None:
            self.basis.unfreeze()

    def _check(self) -> None:
        """Freeze once a limit is reached."""
        done = (self.n_episodes is not None and self.episodes >= self.n_episodes) or (
            self.n_timesteps is not None and self.timesteps >= self.n_timesteps
        )
        if done and not self.frozen and self.basis is not None:
            self.basis.freeze()
            self.frozen = True
            self._record_figure()
            if self.verbose:
                print(f"AdaptationSchedule: basis frozen at {self.basis.n_basis} functions, step {self.num_timesteps}")

    def _record_figure(self) -> None:
        """Put a picture of the frozen basis in TensorBoard (:func:`record_figure`)."""
        record_figure(self.model, self.num_timesteps)

    def _on_step(self) -> bool:
        if self.basis is None or self.frozen:
            return True
        self.timesteps += 1
        self.episodes += int(np.count_nonzero(self.locals.get("dones", [False])))
        self._check()
        return True


def record_figure(model: BaseAlgorithm, step: int) -> bool:
    """Write a picture of ``model``'s basis to TensorBoard as ``basis/figure`` at ``step`` (the value and the tiles
    in 2-D, a histogram by scale and dimensions above; :func:`sb3_mawb.plotting.plot_basis`) when the model logs to
    TensorBoard. Without matplotlib it warns once, naming the ``plots`` extra, and draws nothing.

    :param model: a model with a logger (set up by ``learn``).
    :param step: the timestep the picture is written at.
    :return: whether a picture was written.
    """
    if not any(isinstance(f, TensorBoardOutputFormat) for f in model.logger.output_formats):
        return False
    from sb3_mawb.plotting import record_basis_figure

    try:
        record_basis_figure(cast("AdaptiveLinearSarsa", model))
    except ImportError:  # matplotlib, the plots extra, is not installed
        _warn_no_matplotlib()
        return False
    model.logger.dump(step=step)
    return True


@functools.cache
def _warn_no_matplotlib() -> None:
    """The one warning of a process that has no matplotlib for the basis pictures."""
    warnings.warn(
        "The basis picture (basis/figure in TensorBoard) needs matplotlib, which is not installed: "
        "pip install 'sb3_mawb[plots]'. Training goes on without pictures.",
        UserWarning,
        stacklevel=3,
    )


class BasisFigure(BaseCallback):
    """Put a picture of the basis in TensorBoard (``basis/figure``, :func:`record_figure`) every ``figure_freq``
    steps and when ``learn`` ends: a fixed basis, an adaptive one while it grows, with or without
    :class:`AdaptationSchedule`. It draws only when the model logs to TensorBoard (``tensorboard_log``).

    :param figure_freq: steps between pictures (None: only at the end of ``learn``).
    :param verbose: 1 prints a line for each picture.
    """

    def __init__(self, figure_freq: int | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        if figure_freq is not None and (isinstance(figure_freq, bool) or not isinstance(figure_freq, int)
                                        or figure_freq < 1):  # fmt: skip
            raise ValueError(f"figure_freq must be an int >= 1 or None (only at the end), got {figure_freq!r}.")
        self.figure_freq = figure_freq
        self.pictures = 0
        self._drawn_at = -1

    def _draw(self) -> None:
        """One picture at the current step (none if there is one: rl-zoo3 ends its first callback twice)."""
        if self._drawn_at != self.num_timesteps and record_figure(self.model, self.num_timesteps):
            self._drawn_at = self.num_timesteps
            self.pictures += 1
            if self.verbose:
                n_basis = cast("AdaptiveLinearSarsa", self.model).basis.n_basis
                print(f"BasisFigure: basis/figure at step {self.num_timesteps} ({n_basis} functions)")

    def _on_step(self) -> bool:
        if self.figure_freq is not None and self.n_calls % self.figure_freq == 0:
            self._draw()
        return True

    def _on_training_end(self) -> None:
        self._draw()


class BasisLogger(BaseCallback):
    """Log ``train/n_basis``, ``train/n_candidates``, ``train/splits``, ``train/conjunctions`` every ``log_freq`` steps.

    The learner logs them with its episode summaries; this callback gives a regular timestep axis in TensorBoard.

    :param log_freq: steps between records.
    """

    def __init__(self, log_freq: int = 1000, verbose: int = 0) -> None:
        super().__init__(verbose)
        if log_freq < 1:
            raise ValueError(f"log_freq must be >= 1, got {log_freq}.")
        self.log_freq = int(log_freq)

    def _on_step(self) -> bool:
        if self.n_calls % self.log_freq == 0:
            record_basis_sizes(self.logger, self.model.basis)  # type: ignore[attr-defined]
            self.logger.dump(step=self.num_timesteps)
        return True


__all__ = ["AdaptationSchedule", "BasisFigure", "BasisLogger", "record_figure"]


class EpisodeRecorder(BaseCallback):
    """Record each finished episode as ``(episode, return, length, n_basis, seconds since training started)`` in
    :attr:`rows`; stop training after ``n_episodes`` (None: never).

    ``n_basis`` is the basis size when the episode ends (after the adaptation of its last step: the learner's
    callbacks run after each step's update).

    :param n_episodes: episodes to train for, or None.
    """

    def __init__(self, n_episodes: int | None = None) -> None:
        super().__init__()
        self.n_episodes = None if n_episodes is None else int(n_episodes)
        self.rows: list[tuple[int, float, int, int, float]] = []
        self._start = 0.0

    @property
    def returns(self) -> list[float]:
        """The episode returns so far."""
        return [row[1] for row in self.rows]

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.rows.append(
                    (
                        len(self.rows),
                        float(info["episode"]["r"]),
                        int(info["episode"]["l"]),
                        int(self.model.basis.n_basis),  # type: ignore[attr-defined]
                        time.perf_counter() - self._start,
                    )
                )
        return self.n_episodes is None or len(self.rows) < self.n_episodes

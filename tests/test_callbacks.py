"""The adaptation schedule freezes the basis (weights keep learning) and TensorBoard shows the size history."""

from __future__ import annotations

import glob

import numpy as np
import pytest
from helpers import Actions
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_mawb.callbacks import ADAPTIVE_STEPS, AdaptationSchedule, BasisFigure, BasisLogger
from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

KWARGS = dict(
    basis="mawb", family="bspline", order=2, scale=1, split_tolerance=0.5, conjunction_tolerance=0.05, per_action=True
)


def test_tensorboard_n_basis_grows_then_stays_flat_after_freeze(tmp_path) -> None:
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, tensorboard_log=str(tmp_path),
        policy_kwargs=dict(features_extractor_kwargs=KWARGS),
    )  # fmt: skip
    schedule = AdaptationSchedule(n_timesteps=3000)
    model.learn(6000, callback=[schedule, BasisLogger(log_freq=500)], log_interval=1000)
    basis = model.policy.features_extractor.basis
    assert schedule.frozen and basis.adapting is False
    acc = EventAccumulator(glob.glob(str(tmp_path / "*" / "events.*"))[0], size_guidance={"images": 0})
    acc.Reload()
    events = acc.Scalars("train/n_basis")
    steps = np.array([e.step for e in events])
    sizes = np.array([e.value for e in events])
    assert list(steps) == list(range(500, 6001, 500))
    adaptive, frozen = sizes[steps <= 3000], sizes[steps > 3000]
    assert adaptive[-1] > adaptive[0] > 4  # grew from the 8 initial functions during the adaptive phase
    assert np.all(frozen == adaptive[-1])  # flat once frozen
    assert sizes[-1] == basis.n_basis
    # per action (the default): each action's own basis, logged beside the total
    per_action = np.array([[e.value for e in acc.Scalars(f"train/n_basis_action_{a}")] for a in range(3)])
    np.testing.assert_array_equal(per_action.sum(axis=0), sizes)
    assert per_action[:, -1].tolist() == basis.n_basis_per_action().tolist()
    # the freeze put a picture of the basis into TensorBoard, at the step it froze
    images = acc.Images("basis/figure")
    assert [e.step for e in images] == [3000] and images[0].width > 100 and images[0].height > 100


def test_basis_figure_at_its_frequency_and_at_the_end_without_a_schedule(tmp_path) -> None:
    """An adaptive basis growing throughout (no AdaptationSchedule): a picture every 400 steps and one at the end
    of ``learn`` (1,000 is not a multiple of 400); each picture is the basis of its moment (it grows, so the
    encoded PNGs differ). A model without TensorBoard gets none."""
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, tensorboard_log=str(tmp_path),
        policy_kwargs=dict(features_extractor_kwargs=KWARGS),
    )  # fmt: skip
    figure = BasisFigure(figure_freq=400)
    model.learn(1000, callback=figure)
    assert figure.pictures == 3 and model.basis.n_basis > 8
    (events,) = glob.glob(str(tmp_path / "mawb_sarsa_1" / "events.*"))  # the run is named after the basis
    acc = EventAccumulator(events, size_guidance={"images": 0})
    acc.Reload()
    images = acc.Images("basis/figure")
    assert [e.step for e in images] == [400, 800, 1000]
    assert len({e.encoded_image_string for e in images}) == 3
    silent = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0)
    quiet = BasisFigure(figure_freq=100)
    silent.learn(300, callback=quiet)
    assert quiet.pictures == 0


def test_without_matplotlib_one_warning_names_the_plots_extra(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """matplotlib made unimportable: training goes on, no picture, one warning over two ``learn`` calls."""
    import sys
    import warnings

    from sb3_mawb import callbacks

    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)  # what an install without it raises
    callbacks._warn_no_matplotlib.cache_clear()
    model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0, tensorboard_log=str(tmp_path))
    figure = BasisFigure(figure_freq=100)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.learn(300, callback=figure)
        model.learn(300, callback=figure, reset_num_timesteps=False)
    messages = [str(w.message) for w in caught if "basis picture" in str(w.message)]
    assert len(messages) == 1 and "pip install 'sb3_mawb[plots]'" in messages[0]
    assert figure.pictures == 0 and model.num_timesteps == 600
    callbacks._warn_no_matplotlib.cache_clear()


@pytest.mark.parametrize("freq", [0, -5, 2.5, True])
def test_basis_figure_refuses_a_frequency_that_is_not_a_positive_int(freq: object) -> None:
    with pytest.raises(ValueError, match=f"figure_freq must be an int >= 1 or None .*got {freq!r}"):
        BasisFigure(figure_freq=freq)  # type: ignore[arg-type]


def test_frozen_basis_keeps_learning_weights_and_can_be_reenabled() -> None:
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=1, policy_kwargs=dict(features_extractor_kwargs=KWARGS)
    )
    schedule = AdaptationSchedule(n_episodes=0)
    model.learn(500, callback=schedule)
    ext = model.policy.features_extractor
    # frozen from the first step: never grew (8 one-dimensional functions for each of the 3 actions)
    assert ext.n_basis == 24 and ext.basis.n_splits == ext.basis.n_conjunctions == 0
    before = ext.weights.copy()
    model.learn(500, callback=schedule, reset_num_timesteps=False)
    assert np.abs(ext.weights - before).max() > 0  # weights learned on the frozen basis
    assert ext.n_basis == 24
    schedule.n_episodes = None
    schedule.n_timesteps = 2000
    schedule.reenable()
    model.learn(2000, callback=schedule, reset_num_timesteps=False)
    assert ext.n_basis > 24 and schedule.frozen


def test_schedule_with_no_limit_adapts_for_a_number_of_steps() -> None:
    schedule = AdaptationSchedule()
    assert (schedule.n_episodes, schedule.n_timesteps) == (None, ADAPTIVE_STEPS) == (None, 10_000)


def test_episode_recorder_stops_after_n_episodes_and_records_monitor_values() -> None:
    from sb3_mawb.callbacks import EpisodeRecorder

    model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0)
    recorder = EpisodeRecorder(3)
    model.learn(3 * 200, callback=recorder)  # the recorder stops at 3 episodes, before the bound
    assert [row[0] for row in recorder.rows] == [0, 1, 2]
    assert sum(row[2] for row in recorder.rows) == model.num_timesteps
    assert recorder.returns == [-float(row[2]) for row in recorder.rows]  # -1 per step, no terminal bonus
    assert all(row[3] == 36 for row in recorder.rows)
    assert recorder.rows[0][4] <= recorder.rows[1][4] <= recorder.rows[2][4]


def test_the_loop_without_a_callback_learns_what_it_learns_with_a_callback_that_sees_every_step() -> None:
    # with no callback the loop skips SB3's do-nothing stand-in; a callback given (here in a list) sees every step
    plain = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=3)
    plain.learn(700)
    counter = Actions()
    watched = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=3)
    watched.learn(700, callback=[counter])
    assert counter.n_calls == 700 and len(counter.actions) == 700 and set(counter.actions) == {0, 1, 2}
    np.testing.assert_array_equal(plain.extractor.weights, watched.extractor.weights)
    assert np.abs(plain.extractor.weights).sum() > 0.0
    assert plain._no_callback and not watched._no_callback

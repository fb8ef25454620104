"""Why the car's return falls with dimension: the scaling sweep with one change at a time, and where its policy drives.

Each variant is the ``scaling`` grid's MAWB (order-2 B-splines from scale 0, split 2.0, conjunction 1.0, gamma 0.99,
one shared basis, 20 episodes of 1,000 steps adapting throughout) with one change:

- ``sweep``: none;
- ``per_action``: one growing basis per action;
- ``slope``: the lane rewards multiplied by ``(n - 1) / 18``, so one lane to the right is worth 1/18 at every width
  (as on 19 lanes; collisions and shoulders unchanged; the returns printed are in the task's own rewards);
- ``gamma1``: gamma 1;
- ``default``: default MAWB (no tolerances: the tuning-free growth).

:func:`diagnose` trains the sweep's configuration (run 0's seed) and drives its greedy policy for 2 episodes: steps on
a shoulder, collisions, lane changes and the mean lane position (0 left shoulder, 1 right shoulder); :func:`references`
drives the reference policies (scripted, never changing lanes, always left, random).

:func:`hand_basis_run` asks what a good linear basis would need: it lays by hand onto default MAWB's start the
structure the diagnosis names (:func:`lay_lane_structure`: the lane dimension resolved to the lanes, lane x distance
conjunctions), freezes it and runs Sarsa with the defaults for the sweep's 20 episodes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.bases.base import Growth
from sb3_mawb.bases.growing import GrowingBasis
from sb3_mawb.callbacks import AdaptationSchedule, EpisodeRecorder
from sb3_mawb.envs.car import LANE_LEFT
from sb3_mawb.experiments import Config, grid, learn_episodes, make_model, task_seed
from sb3_mawb.experiments.scaling import REFERENCES as SCALING_REFERENCES
from sb3_mawb.experiments.scaling import drive, sweep

#: a policy to drive: (observation, env) -> action
Policy = Callable[[np.ndarray, gym.Env], int]
VARIANTS = ("sweep", "per_action", "slope", "gamma1", "default")
#: the lane-reward slope the ``slope`` variant holds at every width: that of the 19-lane car
SLOPE_LANES = 19


class LaneSlope(gym.RewardWrapper):
    """Lane rewards (those in [0, 1]) times ``(n - 1) / (SLOPE_LANES - 1)``; outside Monitor, so the episode returns
    recorded stay in the task's own rewards."""

    def __init__(self, env: gym.Env, n_lanes: int) -> None:
        super().__init__(env)
        self.factor = (n_lanes - 1) / (SLOPE_LANES - 1)

    def reward(self, reward: SupportsFloat) -> float:
        """The lane rewards scaled, the others unchanged.

        :param reward: the task's reward.
        """
        value = float(reward)
        return value * self.factor if 0.0 <= value <= 1.0 else value


def sweep_config(dims: int) -> Config:
    """The scaling grid's configuration with ``dims`` state dimensions (``dims - 1`` lanes) in the form this
    investigation measured: one basis shared by the actions (the grid itself now runs the thesis' per-action form;
    the seeds, a function of the label, are the same).

    :param dims: the state dimensions, one of the scaling grid's.
    """
    config = next(c for c in grid("scaling") if c.protocol.env_kwargs["n_lanes"] + 1 == dims)
    return replace(config, extractor_kwargs={**config.extractor_kwargs, "per_action": False})


def variant_model(variant: str, config: Config, seed: int) -> AdaptiveLinearSarsa:
    """The learner of ``variant`` (see the module docstring) for ``config``.

    :param variant: one of :data:`VARIANTS`. :param config: the sweep's configuration. :param seed: the seed.
    """
    if variant == "sweep":
        return make_model(config, seed)
    n_lanes = config.protocol.env_kwargs["n_lanes"]
    cap = config.protocol.max_episode_steps
    env: gym.Env = Monitor(gym.make(config.domain, n_lanes=n_lanes, max_episode_steps=cap))
    extractor, algorithm = dict(config.extractor_kwargs), dict(config.algorithm_kwargs)
    if variant == "per_action":
        extractor["per_action"] = True
    elif variant == "slope":
        env = LaneSlope(env, n_lanes)
    elif variant == "gamma1":
        algorithm["gamma"] = 1.0
    elif variant == "default":
        extractor = {k: v for k, v in extractor.items() if k not in ("split_tolerance", "conjunction_tolerance")}
    else:
        raise ValueError(f"Unknown variant {variant!r}; valid: {list(VARIANTS)}.")
    return AdaptiveLinearSarsa(
        "WaveletPolicy", env, seed=seed, policy_kwargs=dict(features_extractor_kwargs=extractor), **algorithm
    )


def train(variant: str, dims: int, run: int) -> tuple[AdaptiveLinearSarsa, dict[str, Any]]:
    """Train run ``run`` of ``variant`` at ``dims`` dimensions; return the model and its record.

    :param variant: one of :data:`VARIANTS`. :param dims: the state dimensions. :param run: the run's index.
    """
    config = sweep_config(dims)
    start = time.perf_counter()
    model = variant_model(variant, config, task_seed(config, run))
    recorder = EpisodeRecorder()
    schedule = AdaptationSchedule(n_episodes=config.protocol.adaptive_episodes)
    learn_episodes(model, config.protocol.episodes, [schedule, recorder])
    returns = [row[1] for row in recorder.rows]
    record = dict(
        variant=variant, dims=dims, run=run, final=returns[-1], last5=float(np.mean(returns[-5:])),
        n_basis=int(model.policy.features_extractor.n_basis), seconds=time.perf_counter() - start,
    )  # fmt: skip
    return model, record


#: the reference policies :func:`references` drives: the sweep's, and always left
REFERENCES: dict[str, Policy] = {**SCALING_REFERENCES, "always left": lambda obs, env: LANE_LEFT}


def variants(names: Sequence[str], dims: Sequence[int], runs: int) -> Iterator[dict[str, Any]]:
    """The record of every run of every variant at every width, as each finishes.

    :param names: some of :data:`VARIANTS`. :param dims: state dimensions. :param runs: runs of each.
    """
    for variant in names:
        for d in dims:
            for run in range(runs):
                yield train(variant, d, run)[1]


def references(dims: Sequence[int], episodes: int = 3) -> Iterator[dict[str, Any]]:
    """Each reference policy's mean return over ``episodes`` episodes (seeds 0 ..) at every width.

    :param dims: state dimensions. :param episodes: episodes of each.
    """
    for d in dims:
        for name, policy in REFERENCES.items():
            rows = [drive(d - 1, policy, seed) for seed in range(episodes)]
            yield dict(dims=d, policy=name, ret=float(np.mean([r["ret"] for r in rows])))


def greedy_policy(model: AdaptiveLinearSarsa) -> Policy:
    """``model``'s greedy action as a :data:`Policy` for :func:`~sb3_mawb.experiments.scaling.drive`.

    :param model: the trained model.
    """
    return lambda obs, env: int(model.predict(obs, deterministic=True)[0])


def diagnose(dims: Sequence[int], seeds: Sequence[int] = (100, 101)) -> Iterator[dict[str, Any]]:
    """Train the sweep's configuration (run 0) at every width and drive its greedy policy once per seed.

    :param dims: state dimensions. :param seeds: the driven episodes' seeds.
    """
    for d in dims:
        model, _ = train("sweep", d, 0)
        for seed in seeds:
            row = drive(d - 1, greedy_policy(model), seed)
            yield dict(dims=d, seed=seed, **row)


#: the scale of the distance atoms in :func:`lay_lane_structure`'s conjunctions: resolution 16, order-2 B-splines
#: 3 / 16 = 0.19 of the sensor range wide; a car 15 m (0.1) ahead is hit in the next step
HAND_DISTANCE_SCALE = 4
#: :func:`hand_basis_run`'s two bases: the structure laid onto default MAWB's start, and the same without the start's
#: one-dimensional distance atoms (a basis MAWB cannot reach: it never removes a function)
HAND_BASES = ("on the start", "without the distance atoms")


def lane_scale(n_lanes: int) -> int:
    """The coarsest scale ``j`` with ``2^j >= n + 1``: its ``2^j + 2`` order-2 B-splines on the lane coordinate
    ``p / (n + 1)`` tell all ``n + 2`` lane positions (both shoulders included) apart (their values there have rank
    ``n + 2``, a test); 4 on 9 lanes, 7 on 99.

    :param n_lanes: the road lanes ``n``.
    """
    return int(n_lanes).bit_length()


def lay_lane_structure(
    model: AdaptiveLinearSarsa, distance_scale: int = HAND_DISTANCE_SCALE, distance_atoms: bool = True
) -> dict[str, int]:
    """Grow MAWB's fresh start on the car by hand, through the basis' own growth operations (each change
    applied to the weights as the learner applies a rule's), into the structure the diagnosis (docs/RESULTS.md, "Why
    the return falls with dimension") says the task needs, and freeze it:

    - the lane dimension split to :func:`lane_scale` (every lane position its own functions; splits, eq. 5.1);
    - for each lane function, and each lane ``i`` in its support, the conjunctions (chapter 6) with the distance
      atoms at ``distance_scale`` of lanes ``i - 1``, ``i`` and ``i + 1``: the car ahead in the lane each action
      leads to;
    - ``distance_atoms=False`` also removes the start's one-dimensional distance atoms, which are active at every
      state and add to Q whatever the agent's lane.

    :param model: an untrained MAWB model of :func:`~sb3_mawb.experiments.scaling.sweep` on ``NLaneCar-v0`` (from the
        atoms at scale 0; the defaults' shared basis, or the thesis' one per action, each owner given the structure).
    :param distance_scale: the scale of the distance atoms in the conjunctions.
    :param distance_atoms: keep the start's one-dimensional distance atoms.
    :return: the lane scale, the lane functions, the conjunctions and the functions at the end.
    """
    extractor = model.policy.features_extractor
    basis, sarsa = extractor.basis, extractor.sarsa
    if not isinstance(basis, GrowingBasis) or basis.n_splits or basis.n_conjunctions:
        grown = f" after {basis.n_splits} splits and {basis.n_conjunctions} conjunctions" if isinstance(
            basis, GrowingBasis
        ) else ""  # fmt: skip
        raise ValueError(
            f"lay_lane_structure needs an untrained MAWB model (a growing basis that has not grown), got "
            f"{type(basis).__name__}{grown}; pass a fresh make_model(sweep('default', [dims])[0], seed)."
        )
    n_lanes = basis.n_dims - 1
    top = lane_scale(n_lanes)

    def one_dimensional(dim: int) -> list[int]:
        atoms = [(int(t), basis.store.atoms_of(int(t))) for t in basis.store.live_ids()]
        return [t for t, key in atoms if len(key) == 1 and int(basis.atoms.dim[key[0]]) == dim]

    for _ in range(top - basis.scale):
        for tile in one_dimensional(n_lanes):
            sarsa.apply(basis.split(tile, 0), basis.capacity, basis.shrink)
    lane_atoms = sorted({basis.store.atoms_of(t)[0] for t in one_dimensional(n_lanes)})
    resolution = basis.atoms.resolution(0, top)
    low, high = basis.family.support
    translations = basis.family.translations(basis.atoms.resolution(0, distance_scale))
    growth = Growth()
    for a in lane_atoms:
        k = int(basis.atoms.k[a])
        lanes = [i for i in range(1, n_lanes + 1) if k + low < i / (n_lanes + 1) * resolution < k + high]
        for dim in sorted({d for i in lanes for d in (i - 2, i - 1, i) if 0 <= d < n_lanes}):
            for kd in translations:
                key = basis.store.canonical((a, basis.atoms.atom(dim, 0, distance_scale, int(kd))))
                for owner in basis.owners:
                    if basis.store.find(owner, key) < 0:
                        growth.added.append(basis.add_tile(owner, key))
    if not distance_atoms:
        for dim in range(n_lanes):
            for tile in one_dimensional(dim):
                basis.store.remove(tile)
                growth.removed.append(tile)
        basis.version += 1
    sarsa.apply(growth, basis.capacity, basis.shrink)
    basis.freeze()
    return dict(lane_scale=top, lane_functions=len(lane_atoms), conjunctions=len(growth.added), n_basis=basis.n_basis)


def hand_basis_run(dims: int, run: int, distance_atoms: bool = True, mode: str = "default") -> dict[str, Any]:
    """Run ``run`` of ``mode``'s sweep configuration at ``dims`` dimensions (its seed, Sarsa settings and 20
    episodes of 1,000 steps) on the frozen basis of :func:`lay_lane_structure`: the return of every episode, the
    step size at the end, and the greedy policy driven once (seed ``1000 + run``: steps on a shoulder, collisions).

    :param dims: the state dimensions (``n_lanes + 1``).
    :param run: the run's index.
    :param distance_atoms: keep the start's one-dimensional distance atoms.
    :param mode: the sweep's mode whose configuration runs (a key of :data:`~sb3_mawb.experiments.scaling.MODES`):
        its basis form, Sarsa settings and seeds (the two modes' seeds are the same).
    """
    config = sweep(mode, [dims])[0]
    model = make_model(config, task_seed(config, run))
    built = lay_lane_structure(model, distance_atoms=distance_atoms)
    recorder = EpisodeRecorder()
    learn_episodes(model, config.protocol.episodes, [recorder])
    returns = [float(row[1]) for row in recorder.rows]
    return dict(
        mode=mode, basis=HAND_BASES[0 if distance_atoms else 1], dims=dims, run=run, returns=returns,
        final=returns[-1], alpha=float(model.alpha), greedy=drive(dims - 1, greedy_policy(model), 1000 + run), **built,
    )  # fmt: skip

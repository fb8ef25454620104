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
conjunctions), freezes it and runs Sarsa with the defaults for the sweep's 20 episodes. :func:`cross_split_run`
replaces, at one step of the default mode's run, every lane-blind distance function by its products with the lane
functions (:meth:`~sb3_mawb.bases.growing.GrowingBasis.cross_split`, Q unchanged).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.adaptation.auto import DEFAULT_CONFIDENCE, growth_score
from sb3_mawb.adaptation.host import RuleBasis
from sb3_mawb.bases.atoms import AtomQuery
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


def local_distances(basis: GrowingBasis, lane_atom: int) -> set[int]:
    """The distance dimensions that bear on a lane function of the car's basis: ``d`` for the lanes ``d + 1`` within
    one lane of a lane ``i`` in the function's support (lanes ``i - 1``, ``i``, ``i + 1``: the car ahead in the lane
    each action leads to).

    :param basis: the car's growing basis (lane coordinate last).
    :param lane_atom: an atom of the lane dimension.
    """
    n_lanes = basis.n_dims - 1
    _, _, scale, k = basis.atoms.key_of(lane_atom)
    resolution = basis.atoms.resolution(0, scale)
    low, high = basis.family.support
    lanes = [i for i in range(1, n_lanes + 1) if k + low < i / (n_lanes + 1) * resolution < k + high]
    return {d for i in lanes for d in (i - 2, i - 1, i) if 0 <= d < n_lanes}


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
    translations = basis.family.translations(basis.atoms.resolution(0, distance_scale))
    growth = Growth()
    for a in lane_atoms:
        for dim in sorted(local_distances(basis, a)):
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


#: the lane scales of :func:`evidence_trace`'s lane x distance products: the start's (0) and finer lane functions
EVIDENCE_LANE_SCALES = (0, 2, 4, 6)
#: how :class:`ProductEvidence` centres its samples: not at all, ``interaction`` or ``disagreement``
PRODUCT_KINDS = ("plain", "interaction", "disagreement")
#: :func:`evidence_trace`'s products by default, ``(lane scale, kind)``: plain and interaction at every lane scale
EVIDENCE_PRODUCTS = tuple((j, kind) for kind in PRODUCT_KINDS[:2] for j in EVIDENCE_LANE_SCALES)
#: the products :func:`evidence_trace` watches for a cross-split (``--cross-split-evidence``): each kind at lane
#: scales 2 and 4
CROSS_SPLIT_PRODUCTS = tuple((j, kind) for kind in PRODUCT_KINDS for j in (2, 4))


def scores_at(evidence: np.ndarray, confidence: float) -> np.ndarray:
    """:func:`~sb3_mawb.adaptation.auto.growth_score` of each ``(T, S, Q)`` row of ``evidence`` at error
    probability ``confidence``.

    :param evidence: ``(rows, 3)`` evidence rows.
    :param confidence: the error probability of one test.
    """
    return np.array([growth_score(t, s, q, confidence) for t, s, q in evidence.reshape(-1, 3)])


def score_summary(evidence: np.ndarray, n_rows: int) -> dict[str, float]:
    """Of the ``(T, S, Q)`` rows ``evidence``: how many, the largest :func:`~sb3_mawb.adaptation.auto.growth_score`
    at the basis' error probability per row ``DEFAULT_CONFIDENCE / n_rows``, that row's samples and effect size
    ``|S| / sqrt(T Q)`` (the relevance in units of the samples' root mean square), the rows that pass (score >= 1);
    then the largest score and the rows passing at ``DEFAULT_CONFIDENCE`` itself, with no share for the other rows:
    every test whose error probabilities over the rows sum to at most ``DEFAULT_CONFIDENCE`` (a budget per active
    function, per step, for the best few) tests each row at most that strictly, so a row that does not pass there
    passes under none of them.

    :param evidence: ``(rows, 3)`` evidence rows.
    :param n_rows: the basis' live candidate rows (the test's Bonferroni count).
    """
    rows = evidence.reshape(-1, 3)
    shared, alone = scores_at(rows, DEFAULT_CONFIDENCE / max(n_rows, 1)), scores_at(rows, DEFAULT_CONFIDENCE)
    best = int(np.argmax(shared)) if shared.size else -1
    t, s, q = rows[best] if best >= 0 else (0.0, 0.0, 0.0)
    return dict(
        rows=int(shared.size), best_score=float(shared.max(initial=0.0)), best_samples=float(t),
        best_effect=float(abs(s) / np.sqrt(t * q)) if q > 0 else 0.0, passing=int(np.sum(shared >= 1.0)),
        best_score_alone=float(alone.max(initial=0.0)), passing_alone=int(np.sum(alone >= 1.0)),
    )  # fmt: skip


class ProductEvidence:
    """The tuning-free test's evidence ``(T, S, Q)`` (:func:`~sb3_mawb.adaptation.auto.update_evidence`, one row
    per action) of every product of a lane function at one scale with a start's distance atom (scale 0) of every
    lane, each fed every sample of the adaptive step (no rotation): the conjunctions MAWB's conjunction rule
    (section 7.2, candidates of initial atoms) would test at the start's lane scale, and those it never forms from a
    split lane function. A product is *local* when its distance dimension is that of a lane within one of a lane in
    the lane function's support (the conjunctions of :func:`lay_lane_structure`), else *far*.

    With ``interaction`` a product's sample takes the distance atom minus its mean over the lane function's earlier
    samples: the product's evidence beyond what the lane function carries alone (a dimension's start atoms sum to a
    constant, so a lane function's own relevance shows in every product with it). The mean is of past samples only,
    so under no relevance the samples are still a martingale difference sequence and the test's boundary holds.

    With ``disagreement`` a product is a child of a cross-split of the distance atom
    (:meth:`~sb3_mawb.bases.growing.GrowingBasis.cross_split`) and its sample takes the lane function minus its
    mean over the distance atom's earlier samples (weighted by the distance atom): the child's weight gradient
    beyond its share of the parent's. The children's samples sum to zero at every step (the lane functions sum to a
    constant), so they measure only whether the children's gradients disagree, which is the evidence that the
    distance atom's weight should depend on the lane; every lane function counts where the distance atom is
    active, and the boundary holds as for ``interaction``.

    :param basis: the car's growing basis (lane coordinate last), whose family the functions are of.
    :param scale: the lane functions' scale.
    :param n_actions: the actions (one evidence row each).
    :param interaction: centre the distance atom on its running mean over the lane function's samples.
    :param disagreement: centre the lane function on its running mean over the distance atom's samples.
    """

    def __init__(
        self, basis: GrowingBasis, scale: int, n_actions: int, interaction: bool = False, disagreement: bool = False
    ) -> None:
        if interaction and disagreement:
            raise ValueError(
                "ProductEvidence centres either the distance atom (interaction) or the lane function (disagreement), "
                "got both; pass one of them."
            )
        self.family, self.n_lanes = basis.family, basis.n_dims - 1
        self.resolution = basis.atoms.resolution(0, scale)
        self.lane_translations = self.family.translations(self.resolution)
        self.distance_translations = self.family.translations(basis.atoms.resolution(0, 0))
        shape = (len(self.lane_translations), self.n_lanes, len(self.distance_translations), n_actions)
        self.T, self.S, self.Q = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self.interaction, self.disagreement = bool(interaction), bool(disagreement)
        #: per lane function, its samples so far and the sums of the distance atoms over them
        self.lane_samples, self.distance_sums = np.zeros(shape[0]), np.zeros(shape[:3])
        #: per distance atom the sum of its values, per product the sum of the distance atom times the lane function
        self.distance_weights, self.product_sums = np.zeros(shape[1:3]), np.zeros(shape[:3])
        low, high = self.family.support
        lanes = np.arange(1, self.n_lanes + 1) / (self.n_lanes + 1) * self.resolution  # lane i's lane coordinate
        inside = (self.lane_translations[:, None] + low < lanes) & (lanes < self.lane_translations[:, None] + high)
        #: ``(lane functions, distance dimensions)``: the distance dimension ``d`` (lane ``d + 1``) is within one
        #: lane of a lane in the function's support
        self.local = np.zeros((len(self.lane_translations), self.n_lanes), dtype=bool)
        for shift in (-1, 0, 1):
            self.local[:, max(shift, 0) : self.n_lanes + min(shift, 0)] |= inside[
                :, max(-shift, 0) : self.n_lanes - max(shift, 0)
            ]

    def add(self, s: np.ndarray, action: int, centred: float) -> None:
        """Add the samples ``centred * L_k(lane) g_t(distance_d)`` of the products active at the scaled state ``s``
        (with ``interaction``, ``g_t(distance_d)`` minus its mean over ``L_k``'s earlier samples; with
        ``disagreement``, ``L_k(lane)`` minus its mean over ``g_t``'s, for every ``k`` where ``g_t`` is active).

        :param s: the scaled state, lane coordinate last.
        :param action: the action taken.
        :param centred: the TD error minus its running mean (the growth samples' centring).
        """
        lane = np.array([s[-1]])
        lane_values = np.array([float(self.family.atom(lane, self.resolution, int(k))[0]) for k in
                                self.lane_translations])  # fmt: skip
        distance = np.stack([self.family.atom(s[:-1], 1, int(t)) for t in self.distance_translations], axis=1)
        if self.disagreement:
            seen = self.distance_weights > 0.0
            share = np.divide(self.product_sums, self.distance_weights, out=np.zeros_like(self.product_sums),
                              where=seen)  # fmt: skip
            mean = np.where(seen, share, lane_values[:, None, None])  # a first sample is its own mean (0)
            x = centred * distance * (lane_values[:, None, None] - mean)
            self.T[..., action] += distance != 0.0
            self.S[..., action] += x
            self.Q[..., action] += x * x
            self.distance_weights += distance
            self.product_sums += lane_values[:, None, None] * distance
            return
        for k in np.flatnonzero(lane_values):
            factor, on = distance, distance != 0.0
            if self.interaction:
                seen = self.lane_samples[k]
                factor = distance - (self.distance_sums[k] / seen if seen else distance)
                on = np.ones_like(on)
                self.lane_samples[k] += 1.0
                self.distance_sums[k] += distance
            x = centred * lane_values[k] * factor
            self.T[k, :, :, action] += on
            self.S[k, :, :, action] += x
            self.Q[k, :, :, action] += x * x

    def summary(self, n_rows: int) -> dict[str, dict[str, float]]:
        """:func:`score_summary` of the ``local`` and the ``far`` products.

        :param n_rows: the basis' live candidate rows (the test's Bonferroni count).
        """
        evidence = np.stack([self.T, self.S, self.Q], axis=-1)
        return {name: score_summary(evidence[mask], n_rows) for name, mask in (("local", self.local),
                                                                              ("far", ~self.local))}  # fmt: skip


def feed_products(
    basis: RuleBasis, products: Sequence[ProductEvidence], after: Callable[[int], None] | None = None
) -> None:
    """Wrap ``basis.adapt`` so that each adaptive step, after the basis' own, also adds its sample to each of
    ``products`` (centred as the rule centres it) and then calls ``after`` with the steps so far; the learner's run
    is unchanged.

    :param basis: a tuning-free MAWB basis on the car.
    :param products: the products to feed.
    :param after: called with the adaptive steps so far after each one.
    """
    adapt = basis.adapt
    steps = [0]

    def fed(
        s: np.ndarray, query: AtomQuery, idx: np.ndarray, val: np.ndarray, own: np.ndarray, n: int, action: int,
        delta: float,
    ) -> Growth | None:  # fmt: skip
        growth = adapt(s, query, idx, val, own, n, action, delta)
        for p in products:
            p.add(s, action, delta - basis.error_mean)
        steps[0] += 1
        if after is not None:
            after(steps[0])
        return growth

    basis.adapt = fed  # type: ignore[method-assign]  # an observer of this measurement's runs only


def candidate_scores(basis: RuleBasis) -> dict[str, Any]:
    """The basis' own conjunction candidates (its IBFDD rule with ``conjunction_tolerance="auto"``), measured as the
    rule measures them: :func:`score_summary` of all live rows and of those with a lane atom, the median samples of
    a row, and ``sqrt(2 log K)``, about the largest of ``K`` noise rows' ``|S| / sqrt(Q)``.

    :param basis: a tuning-free MAWB basis.
    """
    rule = basis.ibfdd
    if rule is None:
        raise ValueError(
            "candidate_scores needs a basis with conjunction candidates (IBFDD or MAWB), got one that only splits "
            "(AWR); pass the basis of a tuning-free MAWB model, e.g. of sweep('default', [dims])."
        )
    per = rule.rows_per_candidate
    live = rule.candidates.live_ids()
    rows = (live[:, None] * per + np.arange(per)).ravel()
    lane = np.array([any(int(basis.atoms.dim[a]) == basis.n_dims - 1 for a in rule.candidates.atoms_of(int(c)))
                     for c in live], dtype=bool)  # fmt: skip
    evidence = rule.evidence[rows]
    return dict(
        all=score_summary(evidence, rows.size), lane=score_summary(evidence[np.repeat(lane, per)], rows.size),
        median_samples=float(np.median(evidence[:, 0])) if rows.size else 0.0,
        noise_max=float(np.sqrt(2.0 * np.log(max(rows.size, 2)))),
    )  # fmt: skip


def evidence_trace(
    dims: int, run: int, every: int = 2000, episodes: int | None = None,
    kinds: Sequence[tuple[int, str]] = EVIDENCE_PRODUCTS,
) -> dict[str, Any]:  # fmt: skip
    """Run ``run`` of the sweep's default mode at ``dims`` dimensions and watch, every ``every`` adaptive steps,
    where the lane x distance conjunctions' evidence stands against the tuning-free boundary: the basis' own
    candidates (:func:`candidate_scores`, measured as the rule measures them, in rotation) and the products of
    :class:`ProductEvidence` fed every sample, one set per ``(lane scale, kind)`` of ``kinds`` (keyed by the scale
    for ``"plain"``, else ``"<kind> <scale>"``). A score of 1 is the boundary (docs/ALGORITHMS.md section 9). The
    basis' ``adapt`` is wrapped to see each step's state, action and TD error; the run itself is the sweep's, to the
    weight.

    :param dims: the state dimensions (``n_lanes + 1``).
    :param run: the run's index (its seed is the sweep's).
    :param every: adaptive steps between two snapshots.
    :param episodes: episodes to run (default the sweep's 20).
    :param kinds: the products, ``(lane scale, kind)`` with kind one of :data:`PRODUCT_KINDS`.
    """
    config = sweep("default", [dims])[0]
    model = make_model(config, task_seed(config, run))
    basis = model.policy.features_extractor.basis
    assert isinstance(basis, RuleBasis) and isinstance(model.action_space, spaces.Discrete)  # the default mode's
    unknown = sorted({kind for _, kind in kinds} - set(PRODUCT_KINDS))
    if unknown:
        raise ValueError(f"evidence_trace's kinds are {list(PRODUCT_KINDS)}, got {unknown}; pass those.")
    products = [ProductEvidence(basis, j, int(model.action_space.n), kind == "interaction", kind == "disagreement")
                for j, kind in kinds]  # fmt: skip
    names = [str(j) if kind == "plain" else f"{kind} {j}" for j, kind in kinds]
    snapshots: list[dict[str, Any]] = []

    def snapshot(step: int) -> None:
        if step % every == 0:
            own_rows = candidate_scores(basis)
            n_rows = own_rows["all"]["rows"]
            summaries = {name: p.summary(n_rows) for name, p in zip(names, products, strict=True)}
            snapshots.append(dict(step=step, n_basis=int(basis.n_basis), candidates=own_rows, products=summaries))

    feed_products(basis, products, snapshot)
    recorder = EpisodeRecorder()
    schedule = AdaptationSchedule(n_episodes=config.protocol.adaptive_episodes)
    learn_episodes(model, episodes or config.protocol.episodes, [schedule, recorder])
    returns = [float(row[1]) for row in recorder.rows]
    return dict(dims=dims, run=run, returns=returns, conjunctions=int(basis.n_conjunctions), snapshots=snapshots)


#: what :func:`cross_split_run` does after the hand cross-split: freeze the basis, or let default MAWB grow on
CROSS_SPLIT_AFTER = ("frozen", "growing")


def cross_split_distances(basis: GrowingBasis, lane_scale: int, far: bool = True) -> Growth:
    """Cross-split (:meth:`~sb3_mawb.bases.growing.GrowingBasis.cross_split`) every live function of the car's
    basis that holds no lane atom (the start's distance atoms and what splits made of them, chapter 5) into its
    products with the lane functions at ``lane_scale``: every distance function's weight may then depend on the
    lane, and no lane-blind one is left. Q is unchanged.

    ``far=False`` then removes the products of a one-dimensional distance function with a lane function that does not
    bear on it (:func:`local_distances`), as a rule that also pruned would; Q changes by their part.

    :param basis: the car's growing basis (lane coordinate last).
    :param lane_scale: the lane functions' scale.
    :param far: keep the products of distances far from the lane function.
    :return: every cross-split's change, in order.
    """
    lane = basis.n_dims - 1
    growth = Growth()
    for tile in basis.store.live_ids():
        if all(int(basis.atoms.dim[a]) != lane for a in basis.store.atoms_of(int(tile))):
            growth.extend(basis.cross_split(int(tile), lane, lane_scale))
    if not far:
        for tile in list(growth.added):
            key = basis.store.atoms_of(tile)
            if len(key) == 2 and int(basis.atoms.dim[key[0]]) not in local_distances(basis, key[1]):
                basis.store.remove(tile)
                growth.removed.append(tile)
        basis.version += 1
    return growth


def cross_split_run(
    dims: int, run: int, at_step: int, lane_scale: int = HAND_DISTANCE_SCALE, after: str = "frozen",
    episodes: int | None = None, far: bool = True, restart_step: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """Run ``run`` of the sweep's default mode at ``dims`` dimensions, and at adaptive step ``at_step`` cross-split
    every distance function by hand (:func:`cross_split_distances`, applied by the learner as a rule's growth of that
    step); then ``after``: freeze the basis, or keep default MAWB's growth. Until then the run is the sweep's. The
    return of every episode, the functions, the step size at the end and the greedy policy driven once (seed
    ``1000 + run``).

    :param dims: the state dimensions (``n_lanes + 1``).
    :param run: the run's index (its seed is the sweep's).
    :param at_step: the adaptive step after whose own growth the distance functions are cross-split.
    :param lane_scale: the lane functions' scale.
    :param after: one of :data:`CROSS_SPLIT_AFTER`.
    :param episodes: episodes to run (default the sweep's 20).
    :param far: keep the products with distances far from the lane function (see :func:`cross_split_distances`).
    :param restart_step: at the cross-split, set alpha bounds' step size (which only ever falls) back to its start,
        the sweep's ``learning_rate``, as for a basis that began as the cross-split one.
    """
    if after not in CROSS_SPLIT_AFTER:
        raise ValueError(f"after must be one of {list(CROSS_SPLIT_AFTER)}, got {after!r}.")
    config = sweep("default", [dims])[0]
    model = make_model(config, task_seed(config, run))
    basis = model.policy.features_extractor.basis
    assert isinstance(basis, RuleBasis)  # the default mode's
    adapt, steps = basis.adapt, [0]
    made: dict[str, int] = {}

    def crossed(
        s: np.ndarray, query: AtomQuery, idx: np.ndarray, val: np.ndarray, own: np.ndarray, n: int, action: int,
        delta: float,
    ) -> Growth | None:  # fmt: skip
        growth = adapt(s, query, idx, val, own, n, action, delta)
        steps[0] += 1
        if steps[0] == at_step:
            before = basis.n_basis
            change = cross_split_distances(basis, lane_scale, far)
            pruned = len(set(change.added) & set(change.removed))
            made.update(crossed=len(change.removed) - pruned, products=len(change.added) - pruned, pruned=pruned,
                        n_basis_before=before)  # fmt: skip
            if growth is None:
                growth = change
            else:
                growth.extend(change)
            if restart_step:
                model.policy.features_extractor.sarsa.alpha = float(config.algorithm_kwargs["learning_rate"])
            if after == "frozen":
                basis.freeze()
        return growth

    basis.adapt = crossed  # type: ignore[method-assign]  # this measurement's runs only
    recorder = EpisodeRecorder()
    schedule = AdaptationSchedule(n_episodes=config.protocol.adaptive_episodes)
    learn_episodes(model, episodes or config.protocol.episodes, [schedule, recorder])
    returns = [float(row[1]) for row in recorder.rows]
    return dict(
        dims=dims, run=run, at_step=at_step, lane_scale=lane_scale, after=after, far=far, restart_step=restart_step,
        returns=returns,
        final=returns[-1],
        last5=float(np.mean(returns[-5:])), n_basis=int(basis.n_basis), splits=int(basis.n_splits),
        conjunctions=int(basis.n_conjunctions), alpha=float(model.alpha),
        greedy=drive(dims - 1, greedy_policy(model), 1000 + run), **made,
    )  # fmt: skip

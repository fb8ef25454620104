"""The thesis' experiment grids (SPEC section 14): experiment -> configurations of domain, basis and protocol."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: the five domains of chapters 3, 5, 6 and 7 (table 3.5)
DOMAINS = ("DiscontinuousRoom-v0", "MountainCar-v0", "Acrobot4D-v0", "Pinball-v0", "MountainCar3D-v0")
#: the experiments ``scripts/reproduce.py --experiment`` accepts
EXPERIMENTS = ("ch3", "ch5", "ch6", "ch7", "car", "scaling")
#: Sarsa(lambda) settings of section 3.5.1 (the algorithm's defaults, written out so results files are explicit)
SARSA_KWARGS: dict[str, Any] = dict(
    gamma=1.0, trace_decay=0.9, exploration_rate=0.05, step_size="alpha_bounds", learning_rate=1.0
)

# Tolerances: the thesis does not give them (SPEC section 14); they are to be tuned per domain so that the
# adaptive bases add a "reasonable" number of functions, and IBFDD about as many as IFDD. These are starting
# values (the factory defaults: split 5.0 = the author's 500 on his scale, SPEC section 15; conjunction 0.2, the
# author's agent; IFDD threshold 1.0). Override one domain by adding it to TOLERANCES.
DEFAULT_TOLERANCES: dict[str, float] = dict(split_tolerance=5.0, conjunction_tolerance=0.2, ifdd_threshold=1.0)
#: per-domain overrides of DEFAULT_TOLERANCES. NLaneCar-v0, 19 lanes, MAWB scale 0, gamma 0.99, 1 seed, 20
#: episodes: at the defaults MAWB made ~1 conjunction and ~1 split per step (17,000 functions after 5 episodes);
#: with conjunction 1.0 the splits decide: split 1.0 -> 18,876 functions, last return 10; 1.5 -> 10,473, -605;
#: 2.0 -> 2,814, -237 (the thesis: "less than 6000"); 3.0 -> 632, -985; 10.0 -> 334, about -600.
TOLERANCES: dict[str, dict[str, float]] = {"NLaneCar-v0": dict(split_tolerance=2.0, conjunction_tolerance=1.0)}
#: the car task never terminates within its 1000 steps: with gamma 1 its values have no fixed point, so it is
#: discounted (the thesis gives no gamma for it)
CAR_SARSA_KWARGS: dict[str, Any] = {**SARSA_KWARGS, "gamma": 0.99}
#: AWR's split tolerance on tiles (order-0 B-splines): at 5.0 a 2 x 2 tiling on MountainCar-v0 never split in 25
#: episodes (1 seed), at 1.0 neither, at 0.2 it grew to 33 functions (B-spline AWR s1 at 5.0: 45). To be tuned.
TILES_SPLIT_TOLERANCE = 0.2


@dataclass(frozen=True)
class Protocol:
    """How long one run lasts and how long its basis adapts (SPEC section 11).

    :param episodes: episodes per run (ch3: 20; ch5-ch7: 100).
    :param adaptive_episodes: episodes before the basis is frozen (``basis.adapting = False``); 0 for fixed bases.
    :param env_kwargs: keywords for ``gymnasium.make`` (e.g. ``n_lanes``).
    :param max_episode_steps: the episode cap; None keeps gymnasium's registered cap.
    """

    episodes: int
    adaptive_episodes: int = 0
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int | None = None


@dataclass(frozen=True)
class Config:
    """One configuration of a grid: a domain, a labelled basis, the algorithm's keywords and the protocol.

    :param experiment: the experiment name (``"ch3"``, ...).
    :param domain: a registered gymnasium id.
    :param label: a short name of the basis, unique within (experiment, domain).
    :param algorithm_kwargs: keywords for ``AdaptiveLinearSarsa``.
    :param extractor_kwargs: ``features_extractor_kwargs`` (``basis=...``, ``family=...``, ...).
    :param protocol: episodes, adaptive phase, environment keywords.
    """

    experiment: str
    domain: str
    label: str
    algorithm_kwargs: dict[str, Any]
    extractor_kwargs: dict[str, Any]
    protocol: Protocol

    @property
    def key(self) -> str:
        """``experiment/domain/label``: identifies the configuration (and seeds its runs)."""
        return f"{self.experiment}/{self.domain}/{self.label}"


#: table 3.4: label -> fixed-basis keywords, 4, 6 and 8 functions per dimension
CH3_BASES: dict[str, dict[str, Any]] = {
    "B-spline o2 s1 (4)": dict(family="bspline", order=2, scale=1),
    "B-spline o2 s2 (6)": dict(family="bspline", order=2, scale=2),
    "B-spline o4 s2 (8)": dict(family="bspline", order=4, scale=2),
    "D6 s1 (6)": dict(family="d6", scale=1),
    "D8 s1 (8)": dict(family="d8", scale=1),
    "tailless D8 s1": dict(family="d8", scale=1, variant="tailless"),
    "tailless D8 s2": dict(family="d8", scale=2, variant="tailless"),
    "toroidal D4 (4)": dict(family="d4", scale=0, variant="toroidal"),
    "toroidal D6 (6)": dict(family="d6", scale=0, variant="toroidal"),
    "toroidal D8 (8)": dict(family="d8", scale=0, variant="toroidal"),
    "Fourier o3 (4)": dict(family="fourier", order=3),
    "Fourier o5 (6)": dict(family="fourier", order=5),
    "Fourier o7 (8)": dict(family="fourier", order=7),
    "RBF 4": dict(family="rbf", n_centres=4),
    "RBF 6": dict(family="rbf", n_centres=6),
    "RBF 8": dict(family="rbf", n_centres=8),
    "tiles 4": dict(family="tiles", n_tiles=4),
    "tiles 6": dict(family="tiles", n_tiles=6),
    "tiles 8": dict(family="tiles", n_tiles=8),
}

#: 20 episodes, fixed basis (section 3.5.1)
CH3_PROTOCOL = Protocol(episodes=20)
#: 20 adaptive + 80 frozen episodes (sections 5.5, 6.4, 7.4)
ADAPTIVE_PROTOCOL = Protocol(episodes=100, adaptive_episodes=20)


def tolerances(domain: str) -> dict[str, float]:
    """The tolerances used on ``domain``: DEFAULT_TOLERANCES updated by ``TOLERANCES[domain]``."""
    return {**DEFAULT_TOLERANCES, **TOLERANCES.get(domain, {})}


def _bspline(scale: int) -> dict[str, Any]:
    return dict(family="bspline", order=2, scale=scale)


def _tiles(scale: int) -> dict[str, Any]:
    """Tiles "at scale j": as many per dimension as order-2 B-splines there, ``2^j + 2`` (section 5.4: "a fixed
    basis at scale 1 (4 wavelets or tiles per dimension)")."""
    return dict(family="tiles", n_tiles=2**scale + 2)


def _adaptive_tiles(scale: int) -> dict[str, Any]:
    """Adaptive tiles "at scale j": ``2^j + 2`` per dimension as the adaptive basis' scale-0 resolution (the
    factory's ``n_tiles`` counts tiles at ``scale`` 0 and its default scale is 1, which would double them)."""
    return dict(**_tiles(scale), scale=0)


def _adaptive_bases(experiment: str, domain: str) -> dict[str, dict[str, Any]]:
    """label -> extractor keywords of chapters 5-7 on ``domain``."""
    tol = tolerances(domain)
    split = dict(split_tolerance=tol["split_tolerance"])
    conj = dict(conjunction_tolerance=tol["conjunction_tolerance"])
    if experiment == "ch5":
        # fixed scale 1, fixed scale 2, AWR from scale 1; B-splines (order 2) and tiles (chapter 5)
        return {
            "B-spline fixed s1": dict(basis="fixed", **_bspline(1)),
            "B-spline fixed s2": dict(basis="fixed", **_bspline(2)),
            "B-spline AWR s1": dict(basis="awr", **_bspline(1), **split),
            "tiles fixed s1": dict(basis="fixed", **_tiles(1)),
            "tiles fixed s2": dict(basis="fixed", **_tiles(2)),
            "tiles AWR s1": dict(basis="awr", **_adaptive_tiles(1), split_tolerance=TILES_SPLIT_TOLERANCE),
        }
    if experiment == "ch6":
        # IFDD, IFDD+, IBFDD on tiles, IBFDD on order-2 B-splines; scales 1 and 2 (chapter 6)
        out: dict[str, dict[str, Any]] = {}
        for j in (1, 2):
            ifdd = dict(**_tiles(j), ifdd_threshold=tol["ifdd_threshold"])
            out[f"IFDD s{j}"] = dict(basis="ifdd", **ifdd)
            out[f"IFDD+ s{j}"] = dict(basis="ifdd+", **ifdd)
            out[f"IBFDD tiles s{j}"] = dict(basis="ibfdd", **_adaptive_tiles(j), **conj)
            out[f"IBFDD B-spline s{j}"] = dict(basis="ibfdd", **_bspline(j), **conj)
        return out
    if experiment in ("ch7", "car"):
        scales = (1, 2) if experiment == "ch7" else (0, 1, 2)
        out = {}
        for j in scales:
            out[f"MAWB s{j}"] = dict(basis="mawb", **_bspline(j), **split, **conj)
            out[f"IBFDD s{j}"] = dict(basis="ibfdd", **_bspline(j), **conj)
        return out
    raise ValueError(f"No adaptive grid for experiment {experiment!r}; adaptive experiments: ch5, ch6, ch7, car.")


#: lane counts of the scaling sweep: 10..100 state dimensions (section 7.4.6, figures 7.15-7.16)
SCALING_LANES = tuple(range(9, 100, 10))
#: the 19-lane car task (section 7.4.6)
CAR_LANES = 19


def grid(experiment: str) -> list[Config]:
    """Every configuration of ``experiment`` (SPEC section 14), in a stable order.

    - ``ch3``: the 19 fixed bases of table 3.4 on the five domains, 20 episodes.
    - ``ch5`` / ``ch6`` / ``ch7``: the adaptive comparisons of chapters 5-7 on the five domains, 20 adaptive + 80
      frozen episodes.
    - ``car``: MAWB vs IBFDD on the 19-lane ``NLaneCar-v0`` at scales 0, 1, 2, same protocol.
    - ``scaling``: MAWB (order-2 B-splines, scale 0) on ``NLaneCar-v0`` with 9..99 lanes, 20 episodes capped at
      1000 steps (the registered cap), adapting throughout.
    """
    if experiment not in EXPERIMENTS:
        raise ValueError(f"Unknown experiment {experiment!r}; valid: {list(EXPERIMENTS)}.")
    if experiment == "ch3":
        return [
            Config("ch3", d, label, dict(SARSA_KWARGS), dict(basis="fixed", **kw), CH3_PROTOCOL)
            for d in DOMAINS
            for label, kw in CH3_BASES.items()
        ]
    if experiment in ("ch5", "ch6", "ch7"):
        return [
            Config(experiment, d, label, dict(SARSA_KWARGS), kw, ADAPTIVE_PROTOCOL)
            for d in DOMAINS
            for label, kw in _adaptive_bases(experiment, d).items()
        ]
    if experiment == "car":
        protocol = Protocol(episodes=100, adaptive_episodes=20, env_kwargs=dict(n_lanes=CAR_LANES))
        return [
            Config("car", "NLaneCar-v0", label, dict(CAR_SARSA_KWARGS), kw, protocol)
            for label, kw in _adaptive_bases("car", "NLaneCar-v0").items()
        ]
    tol = tolerances("NLaneCar-v0")
    mawb = dict(
        basis="mawb",
        **_bspline(0),
        split_tolerance=tol["split_tolerance"],
        conjunction_tolerance=tol["conjunction_tolerance"],
    )
    return [
        Config(
            "scaling",
            "NLaneCar-v0",
            f"MAWB s0 {n + 1}D",
            dict(CAR_SARSA_KWARGS),
            dict(mawb),
            Protocol(episodes=20, adaptive_episodes=20, env_kwargs=dict(n_lanes=n), max_episode_steps=1000),
        )
        for n in SCALING_LANES
    ]


#: ch3 figure groups (figures 3.16-3.31): functions per dimension -> labels (tailless D8 at scales 1 and 2 sit with
#: 4 and 6, where the thesis counts them; ours have 1 and 3, SPEC section 2)
CH3_GROUPS: dict[str, tuple[str, ...]] = {
    "4 per dimension": (
        "B-spline o2 s1 (4)", "tailless D8 s1", "toroidal D4 (4)", "Fourier o3 (4)", "RBF 4", "tiles 4",
    ),
    "6 per dimension": (
        "B-spline o2 s2 (6)", "D6 s1 (6)", "tailless D8 s2", "toroidal D6 (6)", "Fourier o5 (6)", "RBF 6", "tiles 6",
    ),
    "8 per dimension": (
        "B-spline o4 s2 (8)", "D8 s1 (8)", "toroidal D8 (8)", "Fourier o7 (8)", "RBF 8", "tiles 8",
    ),
}  # fmt: skip
#: table 3.6's columns: its name -> the 6-per-dimension label
TABLE_3_6: dict[str, str] = {
    "Fourier": "Fourier o5 (6)",
    "RBFs": "RBF 6",
    "Tiling": "tiles 6",
    "B-splines": "B-spline o2 s2 (6)",
}
#: tables 5.1, 6.1, 7.1: experiment -> (column title, label A, label B); the verdict says whether A beats B
COMPARISONS: dict[str, list[tuple[str, str, str]]] = {
    "ch5": [
        ("AWR vs. fixed basis (B-splines, s1)", "B-spline AWR s1", "B-spline fixed s1"),
        ("AWR vs. fixed basis (tiles, s1)", "tiles AWR s1", "tiles fixed s1"),
        ("B-splines vs. tile coding (AWR)", "B-spline AWR s1", "tiles AWR s1"),
        # section 5.4: "AWR achieves the performance of an appropriately scaled fixed basis" (scale 2, from scale 1)
        ("AWR s1 vs. fixed basis s2 (B-splines)", "B-spline AWR s1", "B-spline fixed s2"),
        ("AWR s1 vs. fixed basis s2 (tiles)", "tiles AWR s1", "tiles fixed s2"),
    ],
    "ch6": [
        *[(f"IBFDD vs. IFDD (s{j})", f"IBFDD B-spline s{j}", f"IFDD s{j}") for j in (1, 2)],
        *[(f"IBFDD vs. IFDD+ (s{j})", f"IBFDD B-spline s{j}", f"IFDD+ s{j}") for j in (1, 2)],
        *[(f"B-splines vs. tile coding (IBFDD s{j})", f"IBFDD B-spline s{j}", f"IBFDD tiles s{j}") for j in (1, 2)],
    ],
    "ch7": [(f"MAWB vs. IBFDD (s{j})", f"MAWB s{j}", f"IBFDD s{j}") for j in (1, 2)],
    "car": [(f"MAWB vs. IBFDD (s{j})", f"MAWB s{j}", f"IBFDD s{j}") for j in (0, 1, 2)],
}

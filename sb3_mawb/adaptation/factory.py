"""Build an adaptive basis (AWR, IFDD, IFDD+, IBFDD, MAWB) from ``features_extractor_kwargs`` (chapters 5-7)."""

from __future__ import annotations

import math
from typing import Any

from sb3_mawb.adaptation.auto import default_budget
from sb3_mawb.adaptation.host import RuleBasis
from sb3_mawb.adaptation.ifdd import IFDDBasis
from sb3_mawb.adaptation.measures import VARIANTS, check_decay
from sb3_mawb.bases.factory import (
    DEFAULT_MAX_WEIGHTS,
    GROW_INSTEAD,
    OTHER_FAMILIES,
    check_bool,
    check_choice,
    check_int,
    check_n_tiles,
    check_real,
    check_resolution,
    check_size,
    family_keywords,
    family_name,
    wavelet_family,
)
from sb3_mawb.bases.growing import GrowingBasis
from sb3_mawb.bases.tensor import translation_count
from sb3_mawb.wavelets import DEFAULT_TAIL_ENERGY, Family, get_family

#: the adaptive values of ``basis=``
ADAPTIVE_KINDS = ("awr", "ifdd", "ifdd+", "ibfdd", "mawb")
_COMMON = {"max_basis_size", "max_weights", "max_initial_functions"}
_WAVELET = {
    "family", "order", "scale", "variant", "tail_energy", "relevance", "decay", "max_scale", "initial_basis",
    "normalise_values", "n_tiles",
}  # fmt: skip
_ALLOWED = {
    "awr": _COMMON | _WAVELET | {"split_tolerance"},
    "ibfdd": _COMMON | _WAVELET | {"conjunction_tolerance", "max_candidates"},
    "mawb": _COMMON | _WAVELET | {"split_tolerance", "conjunction_tolerance", "max_candidates"},
    "ifdd": _COMMON | {"family", "n_tiles", "ifdd_threshold"},
    "ifdd+": _COMMON | {"family", "n_tiles", "ifdd_threshold"},
}
#: the keywords each adaptive basis takes
ALLOWED_KEYWORDS = _ALLOWED
#: every keyword some adaptive basis takes
ADAPTIVE_KEYWORDS = frozenset().union(*_ALLOWED.values())
#: the keywords of the wavelet rules that only a wavelet family uses (a tile family is sized by ``n_tiles``)
_WAVELET_ONLY = {"order", "variant", "tail_energy"}
#: the most conjunction candidates IBFDD and MAWB may start with unless ``max_candidates`` raises it: every pair of
#: initial atoms on different dimensions, ``D (D - 1) / 2 x n^2`` per owner for ``n`` atoms per dimension, each with
#: its statistics and an entry in the candidates' index (about 300 bytes); this many build in about a second
DEFAULT_MAX_CANDIDATES = 250_000
#: the most functions an adaptive basis may start with unless ``max_initial_functions`` raises it (over every
#: action's basis): each is stored one at a time with its atom and its statistics (about 15 us and 1 kB a function),
#: so this many build in about a second, far fewer than ``max_weights`` allows a fixed basis; about 100 MB, it is also
#: the default growth budget of a tuning-free basis that only splits (at most one split per horizon of 100 steps,
#: about 3 functions: 50,000 steps grew MountainCar-v0 from 36 to about 950, Acrobot-v1 from 4,096 to about 5,500)
DEFAULT_MAX_INITIAL_FUNCTIONS = 100_000
#: the most functions tuning-free MAWB's tensor start may have active at one state (over every action's basis,
#: :func:`tensor_start_fits`): Acrobot-v1's 3^6 = 729 at scale 1 fit, 3^7 = 2,187 or the car's 3^10 at scale 0
#: (every function active everywhere) do not
MAX_TENSOR_START_ACTIVE = 1_000
#: the most functions per function active at a state of the tuning-free tensor start one scale finer than the
#: default (:func:`tensor_start_scale`): a state then updates at least 1/16 of the start
MAX_START_FUNCTIONS_PER_ACTIVE = 16
#: the default of every growth threshold, the same for every domain: a split relative to the running mean score, a
#: confidence test on each conjunction candidate's evidence (:mod:`sb3_mawb.adaptation.auto`); a number is the
#: thesis' tolerance on the measures of chapter 4
AUTO = "auto"


def check_tolerance(name: str, value: Any) -> float | str:
    """``"auto"`` or a real number >= 0 (a threshold on a relevance measure)."""
    if isinstance(value, str):
        if value != AUTO:
            raise ValueError(f"{name} must be 'auto' or a number >= 0, got {value!r}.")
        return value
    return check_real(name, value, 0.0, why=" (a threshold on a relevance; 0 grows at every chance), or 'auto'")


def make_adaptive_basis(
    n_dims: int, basis: str, n_actions: int = 1, per_action: bool = False, **kwargs: Any
) -> GrowingBasis:
    """An adaptive basis over ``[0, 1]^n_dims`` (docs/ALGORITHMS.md sections 7-10).

    Every keyword is checked before anything is built, and an initial basis whose number of weights (functions x
    ``n_actions``, the functions counted over every action's basis) would pass ``max_weights`` is refused from its
    size alone (AWR's full tensor product at scale 1 on 20 dimensions has ``4^20`` functions).

    :param n_dims: the number of state dimensions D.
    :param basis: ``"awr"`` (chapter 5), ``"ibfdd"`` (chapter 6), ``"mawb"`` (chapter 7), ``"ifdd"`` or
        ``"ifdd+"`` (baselines on binary tiles).
    :param n_actions: the number of actions.
    :param per_action: one growing basis per action (the thesis' form) or one shared by every action (default).
    :param kwargs: for the wavelet rules ``family`` (``"bspline"``, ``"haar"``, ``"tiles"`` = order-0 B-spline,
        a Daubechies name), ``order`` (default 2 for B-splines), ``scale`` (default 1; tuning-free AWR and MAWB
        given none of ``scale``, ``n_tiles`` and ``initial_basis`` start one scale finer where that tensor product
        fits with at most 16 functions per active one, :func:`tensor_start_scale`: scale 2 on 1 to 4 dimensions
        for order-2 B-splines), ``variant``,
        ``tail_energy``, ``split_tolerance`` (default ``"auto"``: the thesis' score relative to the running mean
        score, at most one split per horizon, :class:`~sb3_mawb.adaptation.auto.RelativeErrorRule`) and
        ``conjunction_tolerance`` (default ``"auto"``: a time-uniform confidence test on each candidate's evidence,
        :mod:`sb3_mawb.adaptation.auto`); a number is the thesis' tolerance on the measures, ``relevance``
        (``"plain"``, ``"attenuated"``, ``"decayed"``, ``"both"``; default ``"both"``), ``decay`` (default 0.99),
        ``max_basis_size`` (default ``"auto"``: with ``"auto"`` thresholds a basis that only splits, AWR or MAWB
        from the tensor product, grows to ``max_initial_functions``, the memory bound of its start, its pace set by
        the split rule (at most one split per horizon); a basis with conjunctions to 96 functions per state
        dimension for each action's basis, ``96 D n_actions`` in all, or ``96 D`` for a shared basis; with numeric
        thresholds no cap; None: never a cap), ``max_scale`` (default 7), ``initial_basis`` (``"tensor"``, the full
        tensor product, for AWR, which refines the fixed basis of section 5.4;
        ``"atoms"``, the D one-dimensional sets, for IBFDD and MAWB; tuning-free MAWB starts from the tensor product,
        without conjunctions, where it fits, :func:`tensor_start_fits`; tuning-free IBFDD with no ``scale``,
        ``n_tiles`` or ``initial_basis`` given starts at the scale of :func:`ibfdd_start_scale`, from the tensor
        product where that fits in the growth budget, which is then the fixed basis: nothing is left to conjoin),
        ``normalise_values`` (default False: the learner sees ``f(2^j s - k)``, the measures the normal functions; see
        :class:`~sb3_mawb.bases.growing.GrowingBasis`), ``n_tiles`` (tiles per dimension for
        ``family="tiles"``; ``scale`` then defaults to 0, and ``scale=j`` starts from ``n_tiles * 2^j``); for
        IFDD ``n_tiles`` (default 6) and ``ifdd_threshold`` (default ``"auto"``); for every rule ``max_weights``
        (default 10^7) and ``max_initial_functions`` (default
        :data:`DEFAULT_MAX_INITIAL_FUNCTIONS`, 100,000, over every action's basis); for IBFDD and MAWB
        ``max_candidates`` (default :data:`DEFAULT_MAX_CANDIDATES`, 250,000: the initial conjunction candidates,
        ``owners x D (D - 1) / 2 x n^2``, counted before they are built). A keyword the rule or the family does not
        use is a TypeError naming those it takes.
    """
    if not isinstance(basis, str) or basis not in _ALLOWED:
        raise ValueError(f"Unknown adaptive basis {basis!r}; valid values: {list(ADAPTIVE_KINDS)}.")
    unknown = sorted(set(kwargs) - _ALLOWED[basis])
    if unknown:
        raise TypeError(f"basis={basis!r} does not take the keyword(s) {unknown}; it takes {sorted(_ALLOWED[basis])}.")
    n_dims = check_int("n_dims", n_dims, 1)
    n_actions = check_int("n_actions", n_actions, 1)
    per_action = check_bool("per_action", per_action)
    owners = n_actions if per_action else 1  # a per-action basis holds the initial functions once per action
    thresholds: tuple[str, ...] = ("ifdd_threshold",) if basis in ("ifdd", "ifdd+") else ()
    thresholds += ("split_tolerance",) if basis in ("awr", "mawb") else ()
    thresholds += ("conjunction_tolerance",) if basis in ("ibfdd", "mawb") else ()
    tol = {name: check_tolerance(name, kwargs.get(name, AUTO)) for name in thresholds}
    max_basis_size = kwargs.get("max_basis_size", "auto")
    if max_basis_size == "auto":  # the growth budget protects a default run; the thesis' numbers grow uncapped
        max_basis_size = default_budget(n_dims, owners) if AUTO in tol.values() else None
    elif max_basis_size is not None:
        check_int("max_basis_size", max_basis_size, 1, why=" (or None for no cap, or 'auto')")
    limit = check_int("max_initial_functions", kwargs.get("max_initial_functions", DEFAULT_MAX_INITIAL_FUNCTIONS), 1)
    max_weights = check_int("max_weights", kwargs.get("max_weights", DEFAULT_MAX_WEIGHTS), 1)
    if basis in ("ifdd", "ifdd+"):
        family = kwargs.get("family", "tiles")
        if family_name(family) != "tiles":
            raise ValueError(f"IFDD works on binary tiles: family must be 'tiles', got {family!r}.")
        n_tiles = check_n_tiles(kwargs.get("n_tiles", 6))
        copies = f"{owners} x " if owners > 1 else ""
        what = f"basis={basis!r}: {copies}D x n_tiles = {copies}{n_dims} x {n_tiles}"
        check_size(owners * n_dims * n_tiles, n_actions, max_weights, what, "fewer n_tiles")
        check_initial(owners * n_dims * n_tiles, what, "fewer n_tiles", limit)
        return IFDDBasis(
            n_dims, n_tiles, tol["ifdd_threshold"], basis == "ifdd+", n_actions, per_action, max_basis_size,
        )  # fmt: skip
    name = family_name(kwargs.get("family", "bspline"))
    if name == "tiles":
        allowed = _ALLOWED[basis] - _WAVELET_ONLY
        family_keywords("haar_tiles", kwargs["family"], kwargs, allowed, f" with basis={basis!r}")
    elif name not in OTHER_FAMILIES:
        family_keywords("wavelet", kwargs.get("family", "bspline"), kwargs, _ALLOWED[basis] - {"n_tiles"},
                        f" with basis={basis!r}")  # fmt: skip
    base_resolution = None
    if name == "tiles":
        family = get_family("bspline", 0)
        base_resolution = kwargs.get("n_tiles")  # tiles per dimension at `scale` 0 (splits double it)
        if base_resolution is not None:
            base_resolution = check_n_tiles(base_resolution)
    elif name in OTHER_FAMILIES:
        raise ValueError(
            f"Adaptive bases split and combine wavelet tiles: family {kwargs['family']!r} is for basis='fixed' only. "
            "Use a wavelet family ('bspline', 'haar', 'db2', ...) or 'tiles'."
        )
    else:
        family = wavelet_family(
            name, kwargs.get("order"), kwargs.get("variant", "full"), kwargs.get("tail_energy", DEFAULT_TAIL_ENERGY)
        )
    split, conj = tol.get("split_tolerance"), tol.get("conjunction_tolerance")
    # n_tiles tiles per dimension are the tiling at scale 0 of that resolution
    scale = kwargs.get("scale", 0 if base_resolution is not None else 1)
    _check_rule_keywords(
        n_dims, basis, family, base_resolution, scale, split, conj, owners, n_actions, max_weights, limit, kwargs
    )
    initial = kwargs.get("initial_basis", "tensor" if basis == "awr" else "atoms")
    base = family.base_resolution if base_resolution is None else base_resolution
    unstated = not {"scale", "n_tiles", "initial_basis"} & set(kwargs)  # the user left the start to us
    if basis in ("awr", "mawb") and split == AUTO and conj in (AUTO, None) and unstated:
        scale = tensor_start_scale(n_dims, family, base, int(scale), owners, int(kwargs.get("max_scale", 7)),
                                   min(limit, max_weights // n_actions))  # fmt: skip
    if basis == "mawb" and "initial_basis" not in kwargs and split == AUTO and conj == AUTO:
        per_dim, width = translation_count(family, base * 2 ** int(scale)), active_per_dimension(family)
        if tensor_start_fits(n_dims, per_dim, width, owners, limit):
            initial, conj = "tensor", None
    if basis == "ibfdd" and conj == AUTO and max_basis_size is not None and unstated:
        scale = ibfdd_start_scale(
            n_dims, family, base, int(scale), owners, max_basis_size, int(kwargs.get("max_scale", 7)),
            int(kwargs.get("max_candidates", DEFAULT_MAX_CANDIDATES)), limit,
        )  # fmt: skip
        if owners * translation_count(family, base * 2**scale) ** n_dims <= max_basis_size:  # within the budget
            initial, conj = "tensor", None
    if kwargs.get("max_basis_size", "auto") == "auto" and split == AUTO and conj is None:
        max_basis_size = limit  # splits only: no candidates, so the memory bound of the start bounds the growth
    return RuleBasis(
        n_dims, family, scale, split, conj, n_actions, per_action, kwargs.get("relevance", "both"),
        kwargs.get("decay", 0.99), basis == "mawb", max_basis_size, kwargs.get("max_scale", 7), initial,
        kwargs.get("normalise_values", False), base_resolution,
    )  # fmt: skip


def active_per_dimension(family: Family) -> int:
    """How many translates of ``family`` are nonzero at a generic point: the length of its support rounded up (3
    for the order-2 B-spline, 1 for Haar and tiles, 3 for db2).

    :param family: the one-dimensional family.
    """
    a, b = family.support
    return int(math.ceil(b - a))


def tensor_start_fits(n_dims: int, per_dim: int, width: int, owners: int, max_initial_functions: int) -> bool:
    """Whether tuning-free MAWB starts from the full tensor product at its initial scale and grows by splits only
    (AWR's start, section 5.4) instead of from the one-dimensional atoms with conjunctions (section 7.1): when the
    tensor product, ``owners x per_dim^D`` functions, is no larger than ``max_initial_functions`` (default
    :data:`DEFAULT_MAX_INITIAL_FUNCTIONS`, the memory and build-time bound of any adaptive start) and a state
    activates at most :data:`MAX_TENSOR_START_ACTIVE` of them, ``owners x min(per_dim, width)^D`` (the step's cost
    is linear in the active functions).

    The products of initial atoms that MAWB's conjunctions add lie in the span of that tensor product (B-spline and
    wavelet scaling functions sum to a constant), so from it there is nothing for them to add; where it can be
    built, a start from the atoms spends its growth on an additive basis first. Measured with the defaults
    (docs/benchmarks/defaults.md, 10 seeds): on Acrobot-v1 (4^6 = 4,096 functions) the atoms start ended at
    -164.8 +- 11.7 after 50,000 steps, the tensor start at -109.8 +- 9.2, the best fixed basis at -107.8 +- 4.5; on
    CartPole-v1 at 25,000 steps 493 from the tensor product against 432 from the atoms, and the tensor product with
    conjunctions on top collapsed to 10-90 in 4 of 5 runs (linearly dependent functions, docs/benchmarks/scaling.md).
    The car from 9 dimensions at scale 1 (4^9 > 100,000) and from 11 at scale 0 keeps the atoms.

    :param n_dims: the state dimension ``D``.
    :param per_dim: the initial atoms per dimension.
    :param width: the atoms of one dimension active at a state (:func:`active_per_dimension`).
    :param owners: the growing bases (the actions, or 1 when shared).
    :param max_initial_functions: the most functions an adaptive basis may start with.
    """
    active = owners * min(per_dim, width) ** n_dims
    return owners * per_dim**n_dims <= max_initial_functions and active <= MAX_TENSOR_START_ACTIVE


def tensor_start_scale(
    n_dims: int, family: Family, base: int, scale: int, owners: int, max_scale: int, max_initial_functions: int
) -> int:
    """The initial scale of tuning-free AWR and MAWB (splits only, from the full tensor product, section 5.4) when
    the user names no ``scale``, ``n_tiles`` or ``initial_basis``: one finer than ``scale`` where the tensor product
    there fits (:func:`tensor_start_fits`, ``max_scale`` allowing) and has at most
    :data:`MAX_START_FUNCTIONS_PER_ACTIVE` functions per function active at a state, ``(n / width)^D <= 16`` for
    ``n`` atoms per dimension of which ``width`` are active; ``scale`` otherwise.

    For order-2 B-splines (``2^j + 2`` atoms per dimension at scale j, 3 active) that is scale 2 on 1 to 4
    dimensions (``2^D`` functions per active one: 36 functions on 2, 1,296 on 4, the fixed basis of the defaults
    benchmark) and scale 1 from 5 (``2^5 = 32`` per active one; Acrobot-v1's 6^6 = 46,656 would have 64). Chosen
    on the defaults benchmark's choose half (docs/benchmarks/defaults.md, 50,000 steps): CartPole-v1 from scale 2
    was 217.8 +- 12.1 at 5,000 steps against 202.2 +- 9.7 from scale 1 (10 seeds; Fourier order 3, the best fixed
    basis there, 241.3 +- 7.1) and 499.7 +- 0.3 at 50,000; the Discontinuous Room -194.8 +- 136.7 at 5,000 against
    -551.5 +- 182.2 (6 seeds); MountainCar-v0 -134.4 +- 3.8 at 50,000 against -124.8 +- 4.2 (6 seeds; every fixed
    basis -141.2 or below). Acrobot-v1 from scale 2 cost 1.89 times the CPU of scale 1 (10,000 steps) and fell
    behind (-149.7 at 50,000 against -83.4, seed 0); two scales finer (scale 3: 100 functions on 2 dimensions,
    11 per active one) lost MountainCar-v0's first 5,000 steps (-199.4 +- 0.6 against -168.1 +- 13.7, 3 seeds),
    and the finest scale that fits the start's bounds (scale 7, 16,900 functions) never left the valley.

    :param n_dims: the state dimension ``D``.
    :param family: the one-dimensional family.
    :param base: its resolution at scale 0 (``n_tiles`` for tiles).
    :param scale: the default initial scale.
    :param owners: the growing bases (the actions, or 1 when shared).
    :param max_scale: the finest scale allowed.
    :param max_initial_functions: the most initial functions.
    """
    finer, width = scale + 1, active_per_dimension(family)
    per_dim = translation_count(family, base * 2**finer)
    fits = tensor_start_fits(n_dims, per_dim, width, owners, max_initial_functions)
    sparse = (per_dim / min(per_dim, width)) ** n_dims <= MAX_START_FUNCTIONS_PER_ACTIVE
    return finer if finer <= max_scale and fits and sparse else scale


def ibfdd_start_scale(
    n_dims: int, family: Family, base: int, scale: int, owners: int, max_basis_size: int, max_scale: int,
    max_candidates: int, max_initial_functions: int,
) -> int:  # fmt: skip
    """The initial scale of tuning-free IBFDD: the finest, from ``scale`` to ``max_scale``, at which the complete
    product of the atoms of two dimensions (``n^2`` functions for ``n`` atoms per dimension; ``n`` on a 1-D task),
    once per owner, fits in the growth budget ``max_basis_size``, and the initial atoms and candidates stay within
    ``max_initial_functions`` and ``max_candidates``; ``scale`` itself when even it does not fit.

    IBFDD never splits (chapter 6): the resolution of its initial atoms is the finest its basis ever has, and a
    conjunction of two of them has that resolution in both of its dimensions. At the budget's finest scale any pair
    of dimensions can be conjoined to its full tensor product. From the scale-1 atoms (4 per dimension) the
    Discontinuous Room's 4 x 4 products cannot isolate the gap in the wall: IBFDD from them ended every episode at
    the 1,000-step cap, and so did the fixed scale-1 B-spline basis from 25,000 steps on (3 seeds, 50,000 steps); at
    this rule's scale 3 (10 per dimension) the fixed tensor basis reached -44.4 and IBFDD from the atoms -52.1 at
    50,000 steps (docs/benchmarks/defaults.md). With the default budget (96 functions per dimension and owner)
    this is scale 3 on 2 and 3 dimensions and scale 4 on 4 to 6.

    :param n_dims: the state dimension ``D``.
    :param family: the one-dimensional family.
    :param base: its resolution at scale 0 (``n_tiles`` for tiles).
    :param scale: the default initial scale, the coarsest returned.
    :param owners: the growing bases (the actions, or 1 when shared).
    :param max_basis_size: the growth budget over every owner.
    :param max_scale: the finest scale allowed.
    :param max_candidates: the most initial conjunction candidates (:func:`check_candidates`).
    :param max_initial_functions: the most initial functions (:func:`check_initial`).
    """
    pairs = n_dims * (n_dims - 1) // 2
    while scale < max_scale:
        n = translation_count(family, base * 2 ** (scale + 1))
        fits = owners * n ** min(n_dims, 2) <= max_basis_size
        if not fits or owners * pairs * n**2 > max_candidates or owners * n_dims * n > max_initial_functions:
            break
        scale += 1
    return scale


def _check_rule_keywords(
    n_dims: int,
    basis: str,
    family: Family,
    base_resolution: int | None,
    scale: Any,
    split: Any,
    conj: Any,
    owners: int,
    n_actions: int,
    max_weights: int,
    limit: int,
    kwargs: dict[str, Any],
) -> None:
    """Check the wavelet rules' keywords and refuse an initial basis (``owners`` copies of it, one per action's own
    basis) above ``max_weights`` (before it is built)."""
    scale = check_int("scale", scale, 0)
    base = family.base_resolution if base_resolution is None else base_resolution
    max_scale = check_int("max_scale", kwargs.get("max_scale", 7), scale, why=f" (scale={scale})")
    check_resolution("scale", scale, base, 0)
    check_resolution("max_scale", max_scale, base, scale)
    check_choice("relevance", kwargs.get("relevance", "both"), tuple(VARIANTS))
    check_decay(check_real("decay", kwargs.get("decay", 0.99), None))
    initial = check_choice("initial_basis", kwargs.get("initial_basis", "tensor" if basis == "awr" else "atoms"),
                           ("tensor", "atoms"))  # fmt: skip
    check_bool("normalise_values", kwargs.get("normalise_values", False))
    per_dim = translation_count(family, base * 2**scale)
    copies = f"{owners} x " if owners > 1 else ""  # one initial basis per action
    if initial == "tensor":
        what = (
            f"basis={basis!r} initial_basis='tensor' (the full tensor product) at scale {scale}: "
            f"{copies}{per_dim}^{n_dims}"
        )
        n_initial = owners * per_dim**n_dims
        fix = GROW_INSTEAD + "initial_basis='atoms', a lower scale"
    else:
        what = f"basis={basis!r} at scale {scale}: {copies}D x {per_dim} = {copies}{n_dims} x {per_dim}"
        n_initial = owners * n_dims * per_dim
        fix = "a lower scale"
    check_size(n_initial, n_actions, max_weights, what, fix)
    check_initial(n_initial, what, fix, limit)
    if conj is not None:
        check_candidates(n_dims, per_dim, owners, basis, scale, kwargs.get("max_candidates", DEFAULT_MAX_CANDIDATES))


def check_initial(n_initial: int, what: str, fix: str, limit: int) -> None:
    """Refuse an adaptive basis that would start with more than ``max_initial_functions`` functions (default
    :data:`DEFAULT_MAX_INITIAL_FUNCTIONS`), counted before any is stored.

    :param n_initial: the initial functions over every action's basis.
    :param what: the configuration and its size formula, for the message.
    :param fix: the keyword changes that make it smaller.
    :param limit: ``max_initial_functions``.
    """
    if n_initial > limit:
        raise ValueError(
            f"This adaptive basis would start too large: {what} = {n_initial:,} functions, above "
            f"max_initial_functions={limit:,} (an adaptive basis stores its functions one at a time, about 15 us and "
            f"1 kB each). Use {fix}, or per_action=False; or raise max_initial_functions."
        )


def check_candidates(n_dims: int, per_dim: int, owners: int, basis: str, scale: int, max_candidates: Any) -> int:
    """Refuse IBFDD's initial candidate set (every pair of initial atoms on different dimensions, for each owner;
    chapter 6) when it would pass ``max_candidates``: counted as ``owners x D (D - 1) / 2 x n^2`` before anything
    is built.

    :param n_dims: the number of state dimensions D.
    :param per_dim: ``n``, the initial atoms per dimension.
    :param owners: the number of bases that each get the candidate set (the actions, or 1 when shared).
    :param basis: ``"ibfdd"`` or ``"mawb"``, for the message.
    :param scale: the initial scale, for the message.
    :param max_candidates: the limit the user gave (default :data:`DEFAULT_MAX_CANDIDATES`).
    :return: the number of candidates.
    """
    limit = check_int("max_candidates", max_candidates, 1, why=" (the most initial conjunction candidates)")
    count = owners * n_dims * (n_dims - 1) // 2 * per_dim**2
    if count > limit:
        copies = f"{owners} bases x " if owners > 1 else ""
        raise ValueError(
            f"basis={basis!r} at scale {scale} would start with {copies}D (D - 1) / 2 x n^2 = {copies}"
            f"{n_dims * (n_dims - 1) // 2:,} x {per_dim}^2 = {count:,} conjunction candidates (every pair of the "
            f"{per_dim} initial atoms per dimension on different dimensions), above max_candidates={limit:,}. Use a "
            "lower scale (the candidates fall fourfold a scale), per_action=False, or basis='awr' (splits only, no "
            "candidates); or raise max_candidates if the memory is there (about 300 bytes a candidate)."
        )
    return count

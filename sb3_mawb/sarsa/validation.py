"""One check for every setting of ``AdaptiveLinearSarsa``, used wherever a setting enters: the constructor, ``learn``,
``load``, ``set_parameters`` and attribute assignment."""

from __future__ import annotations

import inspect
import io
import math
import numbers
import pathlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file

from sb3_mawb.adaptation.factory import ADAPTIVE_KEYWORDS, ALLOWED_KEYWORDS
from sb3_mawb.bases.factory import FIXED_KEYWORDS, check_bool, check_choice, check_int, check_real
from sb3_mawb.sarsa.policies import BasisExtractor

#: the values ``step_size=`` takes (docs/ALGORITHMS.md section 5)
STEP_SIZES = ("alpha_bounds", "constant", "auto")
#: the values ``traces=`` takes
TRACE_KINDS = ("accumulating", "replacing")
#: the keywords of the features extractor that the learner fills in itself
SET_BY_LEARNER = frozenset({"observation_space", "n_actions"})
#: every keyword ``features_extractor_kwargs`` may hold (which of them a basis takes, its factory decides)
EXTRACTOR_KEYWORDS = (
    (frozenset(inspect.signature(BasisExtractor.__init__).parameters) - {"self", "basis_kwargs"} - SET_BY_LEARNER)
    | {"family", "max_weights"}
    | {key for keys in FIXED_KEYWORDS.values() for key in keys}
    | ADAPTIVE_KEYWORDS
)


def check_learning_rate(value: Any) -> Any:
    """``learning_rate``: a finite number > 0, or an SB3 schedule (a callable of the remaining progress) whose value
    at the start (progress 1) is such a number and at the end (progress 0) a finite number >= 0 (section 2.3.1:
    alpha0 of alpha bounds, or the constant step size). Returned unchanged (the saved model keeps what the user
    gave).

    :param value: what the user passed.
    """
    fix = (
        " (alpha0 of step_size='alpha_bounds', or the constant step size): pass e.g. learning_rate=1.0 with "
        "step_size='alpha_bounds' or learning_rate=0.01 with step_size='constant'"
    )
    if callable(value):
        for progress, lowest in ((1.0, "> 0"), (0.0, ">= 0")):  # a schedule may decay to 0 at the end
            at = value(progress)
            real = not isinstance(at, bool) and isinstance(at, numbers.Real) and math.isfinite(at)
            if not real or at < 0 or (progress == 1.0 and at == 0):
                raise ValueError(
                    f"learning_rate is a schedule whose value at progress_remaining={progress} is {at!r}; there it "
                    f"must be a finite number {lowest}{fix}."
                )
        return value
    check_real("learning_rate", value, 0.0, open_low=True, why=fix)
    return value


def _unit(name: str, meaning: str, example: float, open_high: bool = False) -> Callable[[Any], float]:
    """The check of a hyperparameter in ``[0, 1]`` (``[0, 1)`` with ``open_high``)."""
    why = f" ({meaning}: e.g. {name}={example})"
    return lambda value: check_real(name, value, 0.0, 1.0, open_high=open_high, why=why)


#: name -> its check, which returns the value to store (floats as float) or raises a ValueError/TypeError naming the
#: keyword, the value, the allowed values and an example
HYPERPARAMETERS: dict[str, Callable[[Any], Any]] = {
    "learning_rate": check_learning_rate,
    "step_size": lambda value: value if value is None else check_choice("step_size", value, STEP_SIZES),
    "gamma": _unit("gamma", "the discount factor", 0.99),
    "trace_decay": _unit("trace_decay", "lambda of Sarsa(lambda); 0 is Sarsa(0)", 0.9),
    "exploration_rate": _unit("exploration_rate", "epsilon of the epsilon-greedy policy", 0.05),
    "auto_step_start": lambda value: check_real(
        "auto_step_start",
        value,
        0.0,
        1.0,
        open_low=True,
        why=" (the share of the TD error a new function's first step under step_size='auto' may correct: e.g. "
        "auto_step_start=0.1)",
    ),  # fmt: skip
    "traces": lambda value: check_choice("traces", value, TRACE_KINDS),
    "trace_threshold": _unit(
        "trace_threshold", "traces below it are dropped, so 1 or more would drop every trace", 1e-4, open_high=True
    ),
    "stats_window_size": lambda value: check_int("stats_window_size", value, 1, why=" (episodes averaged in logs)"),
}


def check_hyperparameters(values: dict[str, Any]) -> dict[str, Any]:
    """Check every entry of ``values`` that is a hyperparameter of :data:`HYPERPARAMETERS` (others pass through).

    :param values: keyword -> value, e.g. the constructor's arguments or ``load``'s ``custom_objects``.
    :return: the checked values (floats as float) of the hyperparameters among them.
    """
    return {name: HYPERPARAMETERS[name](value) for name, value in values.items() if name in HYPERPARAMETERS}


class Hyperparameter:
    """A checked attribute: assigning runs its :data:`HYPERPARAMETERS` check (a refused value leaves the model as it
    was) and then the owner's ``_hyperparameter_set(name)``; reading goes straight to the instance dictionary (the
    descriptor has no ``__get__``), so the hot path pays nothing."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    if TYPE_CHECKING:  # for type checkers only: at run time reads never enter the descriptor

        def __get__(self, obj: Any, owner: type | None = None) -> Any: ...

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.name] = HYPERPARAMETERS[self.name](value)
        obj._hyperparameter_set(self.name)


def check_action_space(action_space: Any) -> None:
    """Sarsa(lambda) picks one of finitely many actions (section 2.3): refuse any other action space, naming the
    wrapper that turns a bounded Box into a grid of actions.

    :param action_space: the environment's action space.
    """
    if isinstance(action_space, spaces.Discrete):
        return
    hint = (
        "Discretise it, e.g. sb3_mawb.envs.wrappers.DiscreteActions(env, n=3) for n evenly spaced values per "
        "dimension (n ** k actions for k dimensions)"
        if isinstance(action_space, spaces.Box) and len(action_space.shape) == 1
        else "Wrap the environment so that its actions are one gymnasium.spaces.Discrete"
    )
    raise TypeError(
        f"AdaptiveLinearSarsa needs a Discrete action space, got {action_space!r}. {hint}, or use an SB3 algorithm "
        "for continuous actions (SAC, TD3)."
    )


def check_policy_kwargs(policy_class: type, policy_kwargs: dict[str, Any] | None) -> None:
    """Refuse a ``policy_kwargs`` entry that the policy does not take, naming where it belongs: a basis keyword
    inside ``features_extractor_kwargs``, a hyperparameter on ``AdaptiveLinearSarsa`` itself.

    :param policy_class: the policy class (``WaveletPolicy`` or a subclass).
    :param policy_kwargs: what the user passed as ``policy_kwargs``.
    """
    if policy_kwargs is None:
        return
    if not isinstance(policy_kwargs, dict):
        raise TypeError(
            f"policy_kwargs must be a dict, got {type(policy_kwargs).__name__} {policy_kwargs!r}; pass e.g. "
            "policy_kwargs=dict(features_extractor_kwargs=dict(basis='mawb'))."
        )
    params = inspect.signature(policy_class).parameters
    set_by_learner = {"observation_space", "action_space", "lr_schedule", "epsilon"}
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    taken = set(params) - set_by_learner
    for key in policy_kwargs:
        _refuse_learner_setting("policy_kwargs", key, policy_kwargs[key], "policy")
        if key in set_by_learner:
            raise TypeError(f"policy_kwargs holds {key!r}, which AdaptiveLinearSarsa sets itself; remove it.")
        if key in EXTRACTOR_KEYWORDS:
            raise TypeError(
                f"policy_kwargs holds {key}={policy_kwargs[key]!r}, a basis keyword one level too high: pass "
                f"policy_kwargs=dict(features_extractor_kwargs=dict({key}={policy_kwargs[key]!r}))."
            )
        if not takes_any and key not in taken:
            raise TypeError(
                f"{policy_class.__name__} does not take the keyword {key!r} in policy_kwargs; it takes "
                f"{sorted(taken)} (basis keywords go inside features_extractor_kwargs)."
            )
    extractor_kwargs = policy_kwargs.get("features_extractor_kwargs")
    if extractor_kwargs is None:
        return
    if not isinstance(extractor_kwargs, dict):
        raise TypeError(
            f"features_extractor_kwargs must be a dict, got {type(extractor_kwargs).__name__} {extractor_kwargs!r}; "
            "pass e.g. features_extractor_kwargs=dict(basis='mawb', scale=1)."
        )
    extractor_class = policy_kwargs.get("features_extractor_class", BasisExtractor)
    if isinstance(extractor_class, type) and issubclass(extractor_class, BasisExtractor):
        _check_fixed_keywords(extractor_kwargs)
    for key in extractor_kwargs:
        _refuse_learner_setting("features_extractor_kwargs", key, extractor_kwargs[key], "basis")
        if key in SET_BY_LEARNER:
            raise TypeError(f"features_extractor_kwargs holds {key!r}, which the learner sets itself; remove it.")
        if key in taken and key != "features_extractor_class":
            raise TypeError(
                f"features_extractor_kwargs holds {key!r}, a keyword of the policy: pass policy_kwargs=dict({key}=...) "
                "next to features_extractor_kwargs, not inside it."
            )


def _refuse_learner_setting(where: str, key: str, value: Any, of: str) -> None:
    """Refuse a hyperparameter of the learner (or the policy's ``epsilon``) given in ``where``, naming its place."""
    if key in HYPERPARAMETERS or key == "epsilon":
        name = "exploration_rate" if key == "epsilon" else key
        raise TypeError(
            f"{where} holds {key}={value!r}, a setting of the learner, not of the {of}: pass "
            f"AdaptiveLinearSarsa(..., {name}={value!r}) instead."
        )


def _check_fixed_keywords(extractor_kwargs: dict[str, Any]) -> None:
    """Refuse a keyword of the adaptive bases given to ``basis="fixed"`` (the default), naming the bases that take
    it (the family's own keywords are checked by :func:`~sb3_mawb.bases.factory.make_fixed_basis`)."""
    if extractor_kwargs.get("basis", "fixed") != "fixed":
        return
    fixed = {"basis", "observation_bounds", "family", "max_weights"} | {k for ks in FIXED_KEYWORDS.values() for k in ks}
    for key in sorted(set(extractor_kwargs) - fixed):
        takers = [basis for basis, keys in ALLOWED_KEYWORDS.items() if key in keys]
        if key == "per_action" or takers:
            takers = takers or list(ALLOWED_KEYWORDS)
            grower = "mawb" if "mawb" in takers else takers[0]
            raise TypeError(
                f"features_extractor_kwargs holds {key}={extractor_kwargs[key]!r}, a keyword of the adaptive bases "
                f"({', '.join(f'basis={b!r}' for b in takers)}); basis='fixed' (the default) does not grow and does "
                f"not use it. Pass basis={grower!r} to grow the basis, or remove {key}."
            )


def check_learn_arguments(
    model: Any, total_timesteps: Any, log_interval: Any, reset_num_timesteps: Any, progress_bar: Any
) -> int:
    """``learn``'s own arguments and the model's hyperparameters (``load`` accepts ``learning_rate=0`` in
    ``custom_objects``, as rl-zoo3's enjoy loads a model to watch it, so ``learn`` is where it is refused), checked
    before anything is set up (a refused call leaves the model as it was).

    :param model: the learner, whose hyperparameters of :data:`HYPERPARAMETERS` are checked.
    :param total_timesteps: environment steps: an integer >= 1, or a float with an integer value (``1e5``).
    :param log_interval: episodes between log dumps: an integer >= 1, or None for no logs.
    :param reset_num_timesteps: True or False.
    :param progress_bar: True or False.
    :return: ``total_timesteps`` as an int.
    """
    if isinstance(total_timesteps, float) and math.isfinite(total_timesteps) and total_timesteps.is_integer():
        total_timesteps = int(total_timesteps)  # learn(1e5), as SB3's examples write it
    steps = check_int("total_timesteps", total_timesteps, 1, why=" (environment steps to train for)")
    if log_interval is not None:
        check_int("log_interval", log_interval, 1, why=" (episodes between log dumps; None for no logs)")
    check_bool("reset_num_timesteps", reset_num_timesteps)
    check_bool("progress_bar", progress_bar)
    check_hyperparameters({name: value for name, value in vars(model).items() if name in HYPERPARAMETERS})
    return steps


def saved_data(path: str | pathlib.Path | io.BufferedIOBase, custom_objects: dict[str, Any] | None) -> dict[str, Any]:
    """The ``data`` part of an SB3 zip (the algorithm's attributes), a file-like object rewound after reading.

    :param path: the zip's path (``.zip`` may be omitted) or an open file.
    :param custom_objects: replacements for saved objects that cannot be deserialised (SB3's ``custom_objects``).
    """
    position = path.tell() if isinstance(path, io.IOBase) and path.seekable() else None
    data, _, _ = load_from_zip_file(path, device="cpu", custom_objects=custom_objects, load_data=True)
    if position is not None:
        path.seek(position)  # type: ignore[union-attr]
    return data or {}


def algorithm_of(data: dict[str, Any]) -> str:
    """The name of the SB3 (or sb3-contrib) algorithm whose policy class the saved ``data`` holds; several names
    joined by " or " when the file cannot tell them apart (TD3 and DDPG share a policy and keywords), the policy's
    name when no known algorithm uses it.

    :param data: a saved model's ``data`` (see :func:`saved_data`).
    """
    policy = data.get("policy_class")
    if not isinstance(policy, type):
        return "model of unknown kind (its policy_class could not be read)"
    scored = []
    for algorithm in _known_algorithms():
        aliases = getattr(algorithm, "policy_aliases", {}).values()
        if any(isinstance(p, type) and issubclass(policy, p) for p in aliases):
            params = {
                name
                for name in inspect.signature(algorithm.__init__).parameters
                if not name.startswith("_") and name not in inspect.signature(BaseAlgorithm.__init__).parameters
            }
            scored.append((len(params & set(data)) / max(len(params), 1), algorithm.__name__))
    if not scored:
        return f"model with policy {policy.__module__}.{policy.__qualname__}"
    best = max(score for score, _ in scored)
    return " or ".join(sorted(name for score, name in scored if score == best))


def _known_algorithms() -> list[type[BaseAlgorithm]]:
    """The algorithm classes of stable_baselines3 and, when installed, sb3_contrib."""
    import stable_baselines3

    found = [getattr(stable_baselines3, name) for name in ("A2C", "DDPG", "DQN", "PPO", "SAC", "TD3")]
    try:
        import sb3_contrib
    except ImportError:
        return found
    return found + [
        value
        for name in sorted(dir(sb3_contrib))
        if isinstance(value := getattr(sb3_contrib, name), type) and issubclass(value, BaseAlgorithm)
    ]


def check_saved_model(data: dict[str, Any], policy_class: type, algorithm: str) -> None:
    """Refuse a file saved by another algorithm: "this file holds a DQN model, not an AdaptiveLinearSarsa one".

    :param data: the file's ``data`` (see :func:`saved_data`).
    :param policy_class: the policy class this algorithm's files hold (``WaveletPolicy``).
    :param algorithm: this algorithm's name, for the message.
    """
    policy = data.get("policy_class")
    if isinstance(policy, type) and issubclass(policy, policy_class):
        return
    raise ValueError(
        f"This file holds a {algorithm_of(data)} model, not an {algorithm} one: its weights cannot be loaded into "
        f"{algorithm}. Load it with the algorithm that saved it (e.g. stable_baselines3.DQN.load), or give the path "
        f"of a file that {algorithm}.save wrote."
    )


def check_load_keywords(
    data: dict[str, Any], custom_objects: dict[str, Any] | None, constructor: Callable[..., Any], values: dict[str, Any]
) -> None:
    """Check what ``load`` would set on the model (the file's data, then ``custom_objects``, then keywords): each
    hyperparameter by its check; a keyword that is neither a constructor keyword nor a saved attribute is refused.
    ``custom_objects={"learning_rate": 0.0}`` is let through: rl-zoo3's enjoy loads models to watch them so, and
    ``learn`` refuses it.

    :param data: the file's ``data``.
    :param custom_objects: ``load``'s ``custom_objects``.
    :param constructor: the algorithm's ``__init__``, whose keywords ``load`` may override.
    :param values: ``load``'s keywords.
    """
    data = {**data, **(custom_objects or {})}
    if (custom_objects or {}).get("learning_rate", None) == 0:
        del data["learning_rate"]
    known = (set(inspect.signature(constructor).parameters) | set(data)) - {"self"}
    unknown = sorted(set(values) - known)
    if unknown:
        raise TypeError(
            f"load() got the keyword(s) {unknown}, which AdaptiveLinearSarsa neither takes nor saves; its "
            f"hyperparameters are {sorted(HYPERPARAMETERS)}. Check the spelling."
        )
    check_hyperparameters({**data, **values})


__all__ = [
    "HYPERPARAMETERS",
    "STEP_SIZES",
    "TRACE_KINDS",
    "Hyperparameter",
    "algorithm_of",
    "check_hyperparameters",
    "check_learn_arguments",
    "check_learning_rate",
    "check_load_keywords",
    "check_policy_kwargs",
    "check_saved_model",
    "saved_data",
]

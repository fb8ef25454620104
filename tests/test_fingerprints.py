"""Every number the learner computes, pinned: weights, actions, basis growth and saved state of 20 runs, hashed.

The thesis-mode rows name every hyperparameter (epsilon 0.05, gamma 1, lambda 0.9, alpha bounds from 1, numeric
tolerances, one basis per action), so a change of a default never moves them: they must stay bit-identical
forever. The default rows (``"auto"`` growth, the package's defaults) move only when a default changes on purpose;
then rewrite their hashes with ``python tests/test_fingerprints.py --write default`` and say why in the commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_mawb import AdaptiveLinearSarsa

EXPECTED = Path(__file__).parent / "data" / "fingerprints.json"
#: the thesis' algorithm settings (section 3.5.1), named so that no default reaches these runs
THESIS = dict(learning_rate=1.0, step_size="alpha_bounds", gamma=1.0, trace_decay=0.9, exploration_rate=0.05)

#: name -> (group, env id, n_envs, steps, algorithm keywords, features_extractor_kwargs)
# fmt: off
CASES: dict[str, tuple[str, str, int, int, dict[str, Any], dict[str, Any]]] = {
    "fixed_bspline_mc": ("thesis", "MountainCar-v0", 1, 3000, THESIS, dict(family="bspline", order=2, scale=2)),
    "fixed_fourier_acrobot": ("thesis", "Acrobot-v1", 1, 1500, THESIS, dict(family="fourier", order=1)),
    "fixed_tiles_mc": (
        "thesis", "MountainCar-v0", 1, 2000, THESIS, dict(family="tiles", n_tiles=6, binary=False),
    ),
    "fixed_rbf_mc": ("thesis", "MountainCar-v0", 1, 2000, THESIS, dict(family="rbf", n_centres=6)),
    "fixed_db2_replacing": (
        "thesis", "MountainCar-v0", 1, 2000, {**THESIS, "traces": "replacing"}, dict(family="db2", scale=2),
    ),
    "fixed_constant_2envs": (
        "thesis", "MountainCar-v0", 2, 3000, {**THESIS, "step_size": "constant", "learning_rate": 0.005},
        dict(family="bspline", order=2, scale=2),
    ),
    "fixed_auto_step": (
        "thesis", "MountainCar-v0", 1, 2000, {**THESIS, "step_size": "auto", "auto_step_start": 0.01},
        dict(family="bspline", order=2, scale=2),
    ),
    "awr_per_action": (
        "thesis", "MountainCar-v0", 1, 3000, THESIS,
        dict(basis="awr", per_action=True, scale=1, split_tolerance=0.5),
    ),
    "ibfdd_per_action": (
        "thesis", "MountainCar-v0", 1, 3000, THESIS,
        dict(basis="ibfdd", per_action=True, scale=1, conjunction_tolerance=0.1),
    ),
    "mawb_per_action": (
        "thesis", "MountainCar-v0", 1, 3000, THESIS,
        dict(basis="mawb", per_action=True, scale=1, split_tolerance=0.5, conjunction_tolerance=0.1),
    ),
    "mawb_capped_shared": (
        "thesis", "Acrobot-v1", 1, 1500, THESIS,
        dict(basis="mawb", scale=0, split_tolerance=0.5, conjunction_tolerance=0.1, max_basis_size=60),
    ),
    "ifdd_tiles": ("thesis", "MountainCar-v0", 1, 3000, THESIS, dict(basis="ifdd", ifdd_threshold=1.0)),
    "ifddplus_tiles": ("thesis", "MountainCar-v0", 1, 3000, THESIS, dict(basis="ifdd+", ifdd_threshold=0.5)),
    "default_fixed": ("default", "MountainCar-v0", 1, 2000, {}, {}),
    "default_awr": ("default", "MountainCar-v0", 1, 3000, {}, dict(basis="awr")),
    "default_ibfdd": ("default", "Acrobot-v1", 1, 1500, {}, dict(basis="ibfdd")),
    "default_mawb": ("default", "MountainCar-v0", 1, 3000, {}, dict(basis="mawb")),
    "default_mawb_per_action_2envs": ("default", "Acrobot-v1", 2, 1500, {}, dict(basis="mawb", per_action=True)),
    "default_mawb_atoms": ("default", "Acrobot-v1", 1, 1500, {}, dict(basis="mawb", initial_basis="atoms")),
    "default_mawb_tensor": ("default", "Acrobot-v1", 1, 1500, {}, dict(basis="mawb")),  # shared, 4^6 to split
    "default_ifdd": ("default", "MountainCar-v0", 1, 3000, {}, dict(basis="ifdd")),
}
# fmt: on


def fingerprint(name: str) -> str:
    """The SHA-256 of one run's actions, weights, basis size and every tensor of the saved policy state."""
    _, env_id, n_envs, steps, kwargs, fe_kwargs = CASES[name]
    env = make_vec_env(env_id, n_envs=n_envs, seed=3)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", env, seed=3, policy_kwargs=dict(features_extractor_kwargs=fe_kwargs), **kwargs
    )
    actions: list[int] = []

    def record(local: dict[str, Any], _: dict[str, Any]) -> bool:
        actions.extend(int(a) for a in local["actions"])
        return True

    model.learn(steps, callback=record)
    digest = hashlib.sha256()
    digest.update(np.asarray(actions, dtype=np.int64).tobytes())
    digest.update(np.ascontiguousarray(model.extractor.weights).tobytes())
    digest.update(str(model.basis.n_basis).encode())
    for key, value in sorted(model.policy.state_dict().items()):
        digest.update(key.encode())
        if isinstance(value, th.Tensor):
            digest.update(value.detach().cpu().numpy().tobytes())
        else:
            digest.update(repr(value).encode())
    return digest.hexdigest()


def expected() -> dict[str, str]:
    return json.loads(EXPECTED.read_text())


@pytest.mark.parametrize("name", [n for n, case in CASES.items() if case[0] == "thesis"])
def test_thesis_mode_runs_are_bit_identical(name: str) -> None:
    assert fingerprint(name) == expected()[name]


@pytest.mark.parametrize("name", [n for n, case in CASES.items() if case[0] == "default"])
def test_default_runs_are_unchanged(name: str) -> None:
    assert fingerprint(name) == expected()[name]


if __name__ == "__main__":  # python tests/test_fingerprints.py --write thesis|default|all
    if len(sys.argv) != 3 or sys.argv[1] != "--write" or sys.argv[2] not in ("thesis", "default", "all"):
        sys.exit("usage: python tests/test_fingerprints.py --write thesis|default|all")
    table = expected() if EXPECTED.exists() else {}
    for case_name, case in CASES.items():
        if sys.argv[2] in ("all", case[0]):
            table[case_name] = fingerprint(case_name)
            print(case_name, table[case_name])
    EXPECTED.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")

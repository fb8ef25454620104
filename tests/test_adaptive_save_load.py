"""save/load in the middle of adaptation: same basis, same predictions, training continues and still adapts."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

CASES = {
    "mawb": dict(basis="mawb", family="bspline", order=2, scale=1, split_tolerance=0.5, conjunction_tolerance=0.05),
    "awr": dict(basis="awr", family="bspline", order=1, scale=1, split_tolerance=0.5),
    "ifdd+": dict(basis="ifdd+", n_tiles=6, ifdd_threshold=0.5),
}


@pytest.mark.parametrize("name", list(CASES))
def test_save_load_mid_adaptation(name: str, tmp_path) -> None:
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=dict(features_extractor_kwargs=CASES[name])
    )
    model.learn(3000)
    basis = model.policy.features_extractor.basis
    assert basis.n_basis > len(basis.initial_atoms)  # it grew
    model.save(tmp_path / "m")
    loaded = AdaptiveLinearSarsa.load(tmp_path / "m")
    b2 = loaded.policy.features_extractor.basis
    assert b2.n_basis == basis.n_basis and b2.version == basis.version and b2.n_candidates == basis.n_candidates
    keys = {basis.store.atoms_of(int(t)) for t in basis.function_ids()}
    assert {b2.store.atoms_of(int(t)) for t in b2.function_ids()} == keys
    s1, s2 = basis.get_state(), b2.get_state()
    assert s1.keys() == s2.keys()
    for k in s1:
        np.testing.assert_array_equal(np.asarray(s1[k]), np.asarray(s2[k]), err_msg=k)
    obs = np.random.default_rng(0).uniform(model.observation_space.low, model.observation_space.high, (500, 2))
    q1 = model.policy.features_extractor.q_values(obs)
    q2 = loaded.policy.features_extractor.q_values(obs)
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    loaded.set_env(model.get_env())
    version = b2.version
    loaded.learn(3000, reset_num_timesteps=False)
    assert b2.version > version  # still adapting


def test_predict_after_the_basis_outgrew_its_first_buffers() -> None:
    """predict sizes its buffers to the grown basis (capacity doubles past 1,024 ids)."""
    model = AdaptiveLinearSarsa(
        "WaveletPolicy",
        "MountainCar-v0",
        seed=0,
        policy_kwargs=dict(features_extractor_kwargs=dict(basis="mawb", scale=1, split_tolerance=0.0)),
    )
    model.learn(3000)
    basis = model.policy.features_extractor.basis
    assert basis.capacity > 1024
    obs = np.array([[-0.5, 0.0], [0.3, 0.05]])
    q = model.policy.q_values(obs)
    for row, o in enumerate(obs):
        s, _ = model.policy.features_extractor.scaler.scale(o[None, :])
        idx, val = basis.active(s[0])
        np.testing.assert_allclose(q[row], model.policy.features_extractor.weights[idx].T @ val, rtol=1e-12)
    assert model.predict(obs, deterministic=True)[0].tolist() == np.argmax(q, axis=1).tolist()

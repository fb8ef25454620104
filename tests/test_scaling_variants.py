"""The scaling variants (sb3_mawb.experiments.scaling_variants): each changes one thing of the sweep's setting."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_mawb.envs.car import COLLISION_REWARD, OFFROAD_REWARD
from sb3_mawb.experiments import scaling_variants as script


def test_each_variant_changes_one_setting() -> None:
    config = script.sweep_config(10)
    assert config.protocol.env_kwargs["n_lanes"] == 9
    models = {v: script.variant_model(v, config, seed=0) for v in script.VARIANTS}
    kwargs = {v: m.policy_kwargs["features_extractor_kwargs"] for v, m in models.items()}
    assert kwargs["sweep"] == dict(config.extractor_kwargs)
    assert kwargs["sweep"]["per_action"] is False  # the shared form the investigation measured
    assert kwargs["per_action"] == {**config.extractor_kwargs, "per_action": True}
    assert "split_tolerance" not in kwargs["default"] and kwargs["sweep"]["split_tolerance"] == 2.0
    assert [models[v].gamma for v in ("sweep", "gamma1", "slope")] == [0.99, 1.0, 0.99]


def test_lane_slope_scales_lane_rewards_only() -> None:
    import gymnasium as gym

    wrapper = script.LaneSlope(gym.make("NLaneCar-v0", n_lanes=99), n_lanes=99)
    assert wrapper.factor == pytest.approx(98 / 18)
    np.testing.assert_allclose(
        [wrapper.reward(r) for r in (0.0, 1.0 / 98, 1.0, COLLISION_REWARD, OFFROAD_REWARD)],
        [0.0, 1.0 / 18, 98 / 18, COLLISION_REWARD, OFFROAD_REWARD],
    )


def test_the_scripted_driver_beats_never_changing_lanes() -> None:
    scripted = script.drive(9, script.REFERENCES["scripted"], seed=0)
    stay = script.drive(9, script.REFERENCES["never changing lanes"], seed=0)
    assert scripted["ret"] > 150 > stay["ret"] and stay["changes"] == 0 and scripted["shoulder"] == 0


def test_lane_scale_tells_every_lane_position_apart() -> None:
    assert [script.lane_scale(n) for n in (1, 3, 9, 19, 39, 99)] == [1, 2, 4, 5, 6, 7]  # the first 2^j >= n + 1


@pytest.mark.parametrize(("mode", "distance_atoms"), [("default", True), ("default", False), ("thesis", True)])
def test_lay_lane_structure_counts_and_lane_rank(mode: str, distance_atoms: bool) -> None:
    config = script.sweep(mode, [10])[0]
    model = script.make_model(config, seed=0)
    built = script.lay_lane_structure(model, distance_atoms=distance_atoms)
    basis = model.policy.features_extractor.basis
    owners = len(basis.owners)  # the defaults' shared basis, or the thesis' one per action: each owner gets it all
    assert owners == (3 if mode == "thesis" else 1)
    # 9 lanes: the lane coordinate split to scale 4 (resolution 16, translations -2..15: 18 functions); lane i sits at
    # u = 16 i / 10 = 1.6 i, inside the support (k, k + 3) of atoms k = u - 3 .. u; the distance dimensions of lanes
    # i - 1, i, i + 1 over every atom's lanes number 0, 2, 2, 3, 4, 4, 4, 3, 4, 4, 3, 4, 4, 4, 3, 2, 2, 0 (52), each
    # with the 18 distance atoms of scale 4: 936 conjunctions; the start's 27 distance atoms stay or go
    n_basis = owners * (18 + 936 + 27 * distance_atoms)
    assert built == dict(lane_scale=4, lane_functions=18, conjunctions=936 * owners, n_basis=n_basis)
    assert basis.n_basis == n_basis and not basis.adapting
    assert basis.n_splits == owners * (3 + 4 + 6 + 10)  # every lane function of scales 0-3 split once (2^j + 2)
    keys = {int(t): basis.store.atoms_of(int(t)) for t in basis.store.live_ids()}
    order = sorted(t for t, key in keys.items() if len(key) == 1 and int(basis.atoms.dim[key[0]]) == 9)
    lane_tiles = set(order)
    values = np.zeros((11, len(order)))
    idx, val = np.zeros(basis.max_active, dtype=np.int64), np.zeros(basis.max_active)
    for p in range(11):
        s = np.ones(10)
        s[-1] = min(p / 10, 1 - 1e-12)
        n = basis.active_into(s, idx, val)
        for i, v in zip(idx[:n], val[:n], strict=True):
            if int(i) in lane_tiles:
                values[p, order.index(int(i))] = v
    np.testing.assert_allclose(values.sum(axis=1), owners, atol=1e-12)  # each owner's partition of unity on the lane
    assert np.linalg.matrix_rank(values) == 11  # every lane position, both shoulders too, has its own Q
    with pytest.raises(ValueError, match="untrained MAWB model"):
        script.lay_lane_structure(model)  # a basis that has grown is refused, unchanged
    assert basis.n_basis == n_basis


@pytest.mark.slow
def test_the_start_distance_atoms_are_what_stops_the_hand_structure() -> None:
    # run 0 at 40-D (docs/benchmarks/scaling.md, "What a good linear basis would need"): the same lane structure with
    # the start's distance atoms ends on the left shoulder, without them it drives on the road
    with_atoms, without = (script.hand_basis_run(40, 0, keep) for keep in (True, False))
    assert np.mean(without["returns"][-5:]) > 200.0 and without["greedy"]["shoulder"] == 0
    assert np.mean(with_atoms["returns"][-5:]) < -600.0
    assert without["alpha"] > 10 * with_atoms["alpha"]

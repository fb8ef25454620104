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


def test_product_evidence_local_products_are_the_hand_structure_conjunctions() -> None:
    basis = script.make_model(script.sweep("default", [10])[0], seed=0).policy.features_extractor.basis
    fine, start = script.ProductEvidence(basis, 4, 3), script.ProductEvidence(basis, 0, 3)
    # 9 lanes at scale 4: per lane function, the distance dimensions of lanes i - 1, i, i + 1 of its lanes i, as
    # counted for lay_lane_structure's conjunctions (52 in all); a start's lane atom spans every lane
    local = [0, 2, 2, 3, 4, 4, 4, 3, 4, 4, 3, 4, 4, 4, 3, 2, 2, 0]
    assert fine.local.sum(axis=1).tolist() == local and fine.T.shape == (18, 9, 3, 3)
    assert start.local.all() and start.T.shape == (3, 9, 3, 3)


def test_product_evidence_is_the_rule_own_evidence_when_every_candidate_is_measured(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # with no rotation (a step may walk every candidate), the start's lane x distance products fed every sample are
    # the rule's own candidates, row for row: the same samples and the same self-normalised sums
    from sb3_mawb.adaptation import ibfdd

    monkeypatch.setattr(ibfdd, "WALK_PER_ACTIVE_FUNCTION", 10**9)
    model = script.make_model(script.sweep("default", [10])[0], seed=0)
    basis = model.policy.features_extractor.basis
    products = script.ProductEvidence(basis, 0, 3)
    script.feed_products(basis, [products])
    model.learn(700)
    rule = basis.ibfdd
    assert basis.n_splits > 0 and basis.n_conjunctions == 0 and rule.cycle == 1
    lane_rows = 0
    for c in rule.candidates.live_ids():
        (dim, _, _, t), (lane_dim, _, _, k) = (basis.atoms.key_of(a) for a in rule.candidates.atoms_of(int(c)))
        if lane_dim != 9:
            continue
        lane_rows += 3
        at = (list(products.lane_translations).index(k), dim, list(products.distance_translations).index(t))
        own = rule.evidence[3 * c : 3 * c + 3]
        np.testing.assert_array_equal(own[:, 0], products.T[at])
        np.testing.assert_allclose(own[:, 1] / np.sqrt(own[:, 2]), products.S[at] / np.sqrt(products.Q[at]), atol=1e-12)
    assert lane_rows == products.T.size == 243
    scores = script.candidate_scores(basis)
    mine = products.summary(scores["all"]["rows"])["local"]
    for key, value in scores["lane"].items():
        assert value == pytest.approx(mine[key], abs=1e-12), key


@pytest.mark.slow
def test_evidence_trace_watches_the_sweep_run_unchanged() -> None:
    trace = script.evidence_trace(10, 0, every=500, episodes=1)
    config = script.sweep("default", [10])[0]
    model = script.make_model(config, script.task_seed(config, 0))
    recorder = script.EpisodeRecorder()
    script.learn_episodes(model, 1, [script.AdaptationSchedule(n_episodes=20), recorder])
    assert trace["returns"] == [row[1] for row in recorder.rows]  # the run is the sweep's, to the return
    assert [s["step"] for s in trace["snapshots"]] == [500, 1000]
    scales = [str(j) for j in script.EVIDENCE_LANE_SCALES]
    assert list(trace["snapshots"][0]["products"]) == scales + [f"interaction {j}" for j in scales]
    first = trace["snapshots"][0]
    # 10 dimensions x 3 atoms: C(30, 2) - 10 C(3, 2) = 405 pairs across dimensions, one row per action
    assert first["candidates"]["all"]["rows"] == 3 * 405 and first["products"]["0"]["far"]["rows"] == 0


def test_product_evidence_by_hand_and_its_interaction_beyond_the_lane_function() -> None:
    basis = script.make_model(script.sweep("default", [10])[0], seed=0).policy.features_extractor.basis
    plain, interaction = (script.ProductEvidence(basis, 0, 3, interaction=i) for i in (False, True))
    # scale 0: atoms N B(x - t), B the order-2 B-spline (B(1.5) = 0.75, B(1) = 0.5), N = 1 / ||B||; two samples
    # under action 0 with the TD error minus its mean 1 and 2, the lane at 0.5, every distance 0.5 then 0
    for p in (plain, interaction):
        p.add(np.full(10, 0.5), 0, 1.0)
        p.add(np.array([0.0] * 9 + [0.5]), 0, 2.0)
    n2 = 1.0 / basis.family.norm**2
    at = (1, 4, 1, 0)  # lane atom t = -1, lane 5's distance, distance atom t = -1, action 0
    # plain: 1 (0.75 N)(0.75 N) + 2 (0.75 N)(0.5 N); interaction: the first sample is its own mean (0), the second
    # 2 (0.75 N)(0.5 N - 0.75 N)
    assert plain.T[at] == interaction.T[at] == 2.0
    assert plain.S[at] == pytest.approx(1.3125 * n2, rel=1e-12)
    assert plain.Q[at] == pytest.approx((0.5625**2 + 0.75**2) * n2**2, rel=1e-12)
    assert interaction.S[at] == pytest.approx(-0.375 * n2, rel=1e-12)
    assert interaction.Q[at] == pytest.approx(0.375**2 * n2**2, rel=1e-12)
    assert plain.T[..., 1:].sum() == interaction.T[..., 1:].sum() == 0.0  # nothing under the other actions


def test_product_evidence_disagreement_of_a_cross_split_children_by_hand() -> None:
    basis = script.make_model(script.sweep("default", [10])[0], seed=0).policy.features_extractor.basis
    children = script.ProductEvidence(basis, 0, 3, disagreement=True)
    # the distance atom t = -1 of lane 5 (N B(x + 1)) cross-split by the start's lane atoms t = -2, -1, 0; the first
    # sample (every coordinate 0.5, centred TD error 1) is its own mean: 0 for every child; the second (every
    # coordinate 0, error 2): the distance atom is 0.5 N, the lane atoms 0.5 N, 0.5 N, 0 against their means over
    # the first sample 0.125 N, 0.75 N, 0.125 N
    children.add(np.full(10, 0.5), 0, 1.0)
    children.add(np.zeros(10), 0, 2.0)
    n2 = 1.0 / basis.family.norm**2
    at = (slice(None), 4, 1, 0)
    assert children.T[at].tolist() == [2.0, 2.0, 2.0]  # every child counts where its parent is active
    np.testing.assert_allclose(children.S[at], [0.375 * n2, -0.25 * n2, -0.125 * n2], rtol=1e-12)
    np.testing.assert_allclose(children.Q[at], np.array([0.375, -0.25, -0.125]) ** 2 * n2**2, rtol=1e-12)
    np.testing.assert_allclose(children.S.sum(axis=0), 0.0, atol=1e-12)  # the children's samples sum to zero
    with pytest.raises(ValueError, match="either the distance atom"):
        script.ProductEvidence(basis, 0, 3, interaction=True, disagreement=True)


def test_candidate_scores_refuses_a_basis_without_candidates() -> None:
    from sb3_mawb import AdaptiveLinearSarsa

    extractor = dict(basis="awr", family="bspline", order=2, scale=0)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", policy_kwargs=dict(features_extractor_kwargs=extractor)
    )
    with pytest.raises(ValueError, match="only splits"):
        script.candidate_scores(model.policy.features_extractor.basis)


def test_cross_split_distances_leaves_no_lane_blind_function_and_keeps_q() -> None:
    import gymnasium as gym

    model = script.make_model(script.sweep("default", [10])[0], seed=0)
    model.learn(600)  # weights learnt, some functions split
    basis, sarsa = model.policy.features_extractor.basis, model.policy.features_extractor.sarsa
    env = gym.make("NLaneCar-v0", n_lanes=9)
    env.action_space.seed(0)
    observations = [env.reset(seed=0)[0]] + [env.step(env.action_space.sample())[0] for _ in range(300)]
    before = model.q_values(np.array(observations))
    lane_blind = [int(t) for t in basis.store.live_ids()
                  if all(int(basis.atoms.dim[a]) != 9 for a in basis.store.atoms_of(int(t)))]  # fmt: skip
    n_before = basis.n_basis
    assert basis.n_splits > 0 and len(lane_blind) > 27  # the start's 27 distance atoms, and children of splits
    growth = script.cross_split_distances(basis, 4)
    sarsa.apply(growth, basis.capacity, basis.shrink)
    # each lane-blind function becomes its products with the 18 lane functions of scale 4
    assert growth.removed == lane_blind and len(growth.added) == 18 * len(lane_blind)
    assert basis.n_basis == n_before + 17 * len(lane_blind)
    assert all(any(int(basis.atoms.dim[a]) == 9 for a in basis.store.atoms_of(int(t))) for t in basis.store.live_ids())
    np.testing.assert_allclose(model.q_values(np.array(observations)), before, rtol=0, atol=1e-10)
    assert np.abs(before).max() > 0.1  # the weights are not all zero: the transfers carry them


@pytest.mark.slow
def test_cross_split_run_is_the_sweep_run_until_the_split() -> None:
    config = script.sweep("default", [10])[0]
    model = script.make_model(config, script.task_seed(config, 0))
    recorder = script.EpisodeRecorder()
    script.learn_episodes(model, 1, [script.AdaptationSchedule(n_episodes=20), recorder])
    never = script.cross_split_run(10, 0, at_step=10**6, episodes=1)
    assert never["returns"] == [row[1] for row in recorder.rows] and "crossed" not in never
    frozen = script.cross_split_run(10, 0, at_step=500, after="frozen", episodes=1)
    assert frozen["returns"] != never["returns"] and frozen["products"] == 18 * frozen["crossed"]
    assert frozen["n_basis"] == frozen["n_basis_before"] + 17 * frozen["crossed"]  # nothing grew after it
    with pytest.raises(ValueError, match="after must be one of"):
        script.cross_split_run(10, 0, at_step=500, after="pruned")


def test_cross_split_distances_without_the_far_products_keeps_the_hand_structure_pairs() -> None:
    basis = script.make_model(script.sweep("default", [10])[0], seed=0).policy.features_extractor.basis
    growth = script.cross_split_distances(basis, 4, far=False)
    # the start's 27 distance atoms x 18 lane functions of scale 4, of which the 52 (lane function, distance
    # dimension) pairs of the hand-laid structure (lay_lane_structure's count) x 3 atoms a dimension stay
    assert len(growth.added) == 27 * 18 and len(growth.removed) == 27 + 27 * 18 - 52 * 3
    assert basis.n_basis == 3 + 52 * 3  # the start's 3 lane atoms and the local products

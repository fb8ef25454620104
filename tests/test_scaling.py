"""sb3_mawb.experiments.scaling: the scaling sweep's reference policies, records and table."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from sb3_mawb.envs.car import IDLE
from sb3_mawb.experiments.scaling import (
    REFERENCES,
    append_record,
    drive,
    exponent,
    load_records,
    mean_se,
    plot,
    reference_row,
    sweep,
    table,
)


def test_sweep_has_both_modes_at_every_width() -> None:
    for mode in ("thesis", "default"):
        configs = sweep(mode)
        assert [c.protocol.env_kwargs["n_lanes"] + 1 for c in configs] == list(range(10, 101, 10))
    thesis, default = sweep("thesis", [100])[0], sweep("default", [100])[0]
    assert thesis.extractor_kwargs["per_action"] is True and "split_tolerance" in thesis.extractor_kwargs
    assert "split_tolerance" not in default.extractor_kwargs and "per_action" not in default.extractor_kwargs
    with pytest.raises(ValueError, match="mode must be one of"):
        sweep("tuned")


def test_never_changing_lanes_drives_one_lane_and_its_return_is_the_envs() -> None:
    row = drive(9, REFERENCES["never changing lanes"], seed=4)
    env = gym.make("NLaneCar-v0", n_lanes=9)
    obs, _ = env.reset(seed=4)
    total, collisions, lanes = 0.0, 0, {obs[-1]}
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(IDLE)
        total, collisions = total + reward, collisions + int(info["collision"])
        lanes.add(obs[-1])
        if terminated or truncated:
            break
    assert row["ret"] == pytest.approx(total, abs=1e-9) and row["collisions"] == collisions
    assert row["changes"] == 0 and row["shoulder"] == 0 and len(lanes) == 1


def test_reference_row_drives_every_policy_for_its_episodes() -> None:
    row = reference_row(10, 2)
    assert row["label"] == "references" and row["dims"] == 10
    assert set(row["returns"]) == set(REFERENCES) and all(len(r) == 2 for r in row["returns"].values())
    assert row["returns"]["never changing lanes"][1] == drive(9, REFERENCES["never changing lanes"], 1)["ret"]


def test_table_by_hand(tmp_path: Path) -> None:
    label = sweep("default", [10])[0].label  # the thesis mode's 10-D configuration has the same label
    path = tmp_path / "scaling.jsonl"
    for run, (seconds, env, last) in enumerate(((4.0, 1.0, -100.0), (6.0, 1.5, -300.0))):
        record = dict(mode="default", label=label, run=run, dims=10, seconds=seconds, env_seconds=env)
        append_record(
            path, dict(record, peak_mib=300.0 + run, n_basis=100 + run, n_candidates=50, returns=[-900.0, last])
        )
    refs = {"scripted": [400.0, 200.0], "never changing lanes": [-600.0, -700.0, -800.0], "random": [-1000.0]}
    append_record(path, dict(label="references", dims=10, returns=refs))
    records = load_records(path)
    assert len(records) == 3 and load_records(tmp_path / "none.jsonl") == []
    (row,) = table(records, "default")
    assert table(records, "thesis") == []
    assert row["runs"] == 2 and row["seconds"] == (5.0, 1.0) and row["ratio"] == (4.0, 0.0)
    assert row["peak_mib"] == 301.0 and row["n_basis"] == 100.5 and row["final"] == (-200.0, 100.0)
    assert row["scripted"] == (300.0, 100.0) and row["random"] == (-1000.0, 0.0)
    floor_se = 100.0 / math.sqrt(3.0)
    assert row["never changing lanes"] == pytest.approx((-700.0, floor_se))
    assert row["margin"] == pytest.approx(500.0 / math.hypot(100.0, floor_se))


def test_mean_se() -> None:
    assert mean_se([1.0, 2.0, 3.0]) == pytest.approx((2.0, 1.0 / math.sqrt(3.0)))
    assert mean_se([5.0]) == (5.0, 0.0)
    assert np.isfinite(mean_se([1.0, 1.0])[1])


def test_exponent_and_plot_of_a_power_law(tmp_path: Path) -> None:
    rows = [
        dict(
            dims=d,
            seconds=(2.0 * d**1.5, 0.1 * d),
            final=(-10.0 * d, 5.0),
            runs=3,
            **{"never changing lanes": (-300.0, 9.0)},
        )
        for d in (10, 20, 40)
    ]
    assert exponent(rows) == pytest.approx(1.5, abs=1e-9)
    assert math.isnan(exponent(rows[:1]))
    path = plot(rows, tmp_path / "figures" / "scaling.png", "three widths")
    assert path == tmp_path / "figures" / "scaling.png"
    from matplotlib.image import imread

    image = imread(path)
    assert image.shape[:2] == (400, 1100) and float(image[..., :3].min()) < 0.5

"""rl-zoo3: our algorithm names train through its own train(), save, log, and reload with its enjoy()."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_mawb import AdaptiveLinearSarsa

ROOT = Path(__file__).resolve().parents[1]
ALGOS = ("bspline_sarsa", "fourier_sarsa", "rbf_sarsa", "tiles_sarsa", "awr_sarsa", "ifdd_sarsa",
         "ifddplus_sarsa", "ibfdd_sarsa", "mawb_sarsa")  # fmt: skip


def _run(script: str, *args: str) -> str:
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), *args], capture_output=True, text=True, cwd=ROOT, timeout=600
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out.stdout


def test_every_algorithm_name_has_a_config_for_every_domain() -> None:
    import yaml

    sys.path.insert(0, str(ROOT / "scripts"))
    from zoo import ZOO_ALGOS

    assert tuple(ZOO_ALGOS) == ALGOS
    for name in ALGOS:
        config = yaml.safe_load((ROOT / "zoo_configs" / f"{name}.yml").read_text())
        for env_id in ("default", "MountainCar-v0", "Acrobot4D-v0", "DiscontinuousRoom-v0", "Pinball-v0",
                       "MountainCar3D-v0"):  # fmt: skip
            block = config[env_id]
            assert block["policy"] == "WaveletPolicy"
            assert "features_extractor_kwargs" in block["policy_kwargs"]


def test_train_and_enjoy_mawb_through_rl_zoo3(tmp_path: Path) -> None:
    logs, tb = tmp_path / "logs", tmp_path / "tb"
    _run(
        "train.py", "--algo", "mawb_sarsa", "--env", "MountainCar-v0", "-conf", "zoo_configs/mawb_sarsa.yml",
        "-n", "3000", "-f", str(logs), "--eval-freq", "1000", "--eval-episodes", "2", "-tb", str(tb), "--seed", "1",
    )  # fmt: skip
    run_dir = logs / "mawb_sarsa" / "MountainCar-v0_1"
    model = AdaptiveLinearSarsa.load(run_dir / "MountainCar-v0.zip")
    assert model.num_timesteps == 3000
    basis = model.policy.features_extractor.basis
    assert basis.adaptive and basis.n_basis > 8  # grew from the 2 x 4 one-dimensional atoms
    assert (run_dir / "best_model.zip").exists()  # EvalCallback saved mid-adaptation
    best = AdaptiveLinearSarsa.load(run_dir / "best_model.zip")
    obs = np.random.default_rng(0).uniform(model.observation_space.low, model.observation_space.high, (50, 2))
    assert best.predict(obs, deterministic=True)[0].shape == (50,)
    events = next(tb.rglob("events.out.tfevents.*"))
    acc = EventAccumulator(str(events))
    acc.Reload()
    assert {"train/n_basis", "rollout/ep_rew_mean", "train/conjunctions"} <= set(acc.Tags()["scalars"])
    out = _run(
        "enjoy.py", "--algo", "mawb_sarsa", "--env", "MountainCar-v0", "-f", str(logs), "-n", "400", "--no-render",
        "--deterministic",
    )  # fmt: skip
    assert "Mean reward" in out or "Episode Reward" in out

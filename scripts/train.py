"""Train an sb3_mawb agent through rl-zoo3, e.g. ``python scripts/train.py --algo mawb_sarsa --env MountainCar-v0
-conf zoo_configs/mawb_sarsa.yml`` (every rl-zoo3 ``train`` option works)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from zoo import register  # noqa: E402

if __name__ == "__main__":
    register()
    from rl_zoo3.train import train

    train()

"""Run a trained sb3_mawb agent through rl-zoo3's ``enjoy``, e.g. ``python scripts/enjoy.py --algo mawb_sarsa --env
MountainCar-v0 -f logs/`` (every rl-zoo3 ``enjoy`` option works)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from zoo import register  # noqa: E402

if __name__ == "__main__":
    register()
    from rl_zoo3.enjoy import enjoy

    enjoy()

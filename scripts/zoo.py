"""Register sb3_mawb's algorithm names with rl-zoo3 (its ``ALGOS`` table) so its train/enjoy accept them."""

from __future__ import annotations

import rl_zoo3
import rl_zoo3.enjoy
import rl_zoo3.exp_manager
import rl_zoo3.train

from sb3_mawb import AdaptiveLinearSarsa

#: rl-zoo3 algorithm names; each is AdaptiveLinearSarsa, its basis chosen by the YAML of the same name in zoo_configs/
ZOO_ALGOS = (
    "bspline_sarsa",
    "fourier_sarsa",
    "rbf_sarsa",
    "tiles_sarsa",
    "awr_sarsa",
    "ifdd_sarsa",
    "ifddplus_sarsa",
    "ibfdd_sarsa",
    "mawb_sarsa",
)


def register() -> None:
    """Add :data:`ZOO_ALGOS` to ``rl_zoo3.ALGOS`` and to the copies its train, exp_manager and enjoy modules hold."""
    for module in (rl_zoo3, rl_zoo3.train, rl_zoo3.exp_manager, rl_zoo3.enjoy):
        for name in ZOO_ALGOS:
            module.ALGOS[name] = AdaptiveLinearSarsa

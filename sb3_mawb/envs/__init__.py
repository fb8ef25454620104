"""The thesis' domains as gymnasium environments, registered on import of ``sb3_mawb``."""

from gymnasium.envs.registration import register, registry


def _register(env_id: str, entry_point: str, max_episode_steps: int, **kwargs) -> None:
    """Register ``env_id`` once (importing twice must not warn about re-registration)."""
    if env_id not in registry:
        register(id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps, kwargs=kwargs)


_register("Acrobot4D-v0", "sb3_mawb.envs.acrobot4d:Acrobot4DEnv", 500)
_register("DiscontinuousRoom-v0", "sb3_mawb.envs.room:DiscontinuousRoomEnv", 1000)
_register("MountainCar3D-v0", "sb3_mawb.envs.mountain_car3d:MountainCar3DEnv", 5000)
_register("Pinball-v0", "sb3_mawb.envs.pinball:PinballEnv", 5000, map_name="simple")
_register("PinballMedium-v0", "sb3_mawb.envs.pinball:PinballEnv", 5000, map_name="medium")
_register("PinballHard-v0", "sb3_mawb.envs.pinball:PinballEnv", 5000, map_name="hard")
_register("NLaneCar-v0", "sb3_mawb.envs.car:NLaneCarEnv", 1000)
_register("NLaneCarHighway-v0", "sb3_mawb.envs.car_highway:NLaneCarHighwayEnv", 1000)

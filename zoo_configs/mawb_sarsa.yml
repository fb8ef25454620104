# AdaptiveLinearSarsa with MAWB on order-2 B-splines from scale 1 (chapter 7), 20 adaptive episodes then frozen.
# Sarsa(lambda) settings of section 3.5.1: lambda 0.9, epsilon 0.05, gamma 1, alpha bounds from alpha0 = 1.
# Tolerances are starting values (the thesis tunes them per domain; see sb3_mawb/experiments/grids.py).
# default (every other task, the rl-zoo3 fallback): the package's defaults (epsilon from 1 to 0.05 over 5,000
# steps, gamma 0.999, growth tolerances set by the basis, adapting for 10,000 steps then frozen).
# The thesis' domains name the thesis' settings (section 3.5.1) in MountainCar-v0's block, which the others merge.
default:
  policy: WaveletPolicy
  n_timesteps: !!float 1e5
  policy_kwargs: "dict(features_extractor_kwargs=dict(basis='mawb', family='bspline', order=2, scale=1))"
  callback:
    - sb3_mawb.callbacks.AdaptationSchedule

MountainCar-v0: &thesis
  policy: WaveletPolicy
  n_timesteps: !!float 1e5
  gamma: 1.0
  trace_decay: 0.9
  exploration_rate: 0.05
  learning_rate: 1.0
  step_size: alpha_bounds
  policy_kwargs: "dict(features_extractor_kwargs=dict(basis='mawb', family='bspline', order=2, scale=1, split_tolerance=5.0, conjunction_tolerance=0.2))"
  callback:
    - sb3_mawb.callbacks.AdaptationSchedule:
        n_episodes: 20

Acrobot4D-v0:
  <<: *thesis
  n_timesteps: !!float 2e5

DiscontinuousRoom-v0:
  <<: *thesis
  n_timesteps: !!float 1e5

Pinball-v0:
  <<: *thesis
  n_timesteps: !!float 3e5

MountainCar3D-v0:
  <<: *thesis
  n_timesteps: !!float 3e5

# the 19-lane car task of section 7.4.6 (tolerances of sb3_mawb/experiments/grids.py; discounted: no fixed point at gamma 1)
NLaneCar-v0:
  <<: *thesis
  n_timesteps: !!float 1e5
  gamma: 0.99
  env_kwargs:
    n_lanes: 19
  policy_kwargs: "dict(features_extractor_kwargs=dict(basis='mawb', family='bspline', order=2, scale=0, split_tolerance=2.0, conjunction_tolerance=1.0))"

# The hemisphere sampler with side approaches down to 75 degrees from the vertical and 0.3 rad of orientation
# noise: failures are common, so a few grasps hold both labels for every gripper and object (the tests' small runs).
defaults:
  - hemisphere
  - _self_

polar_max_deg: 75.0
orientation_noise: 0.3

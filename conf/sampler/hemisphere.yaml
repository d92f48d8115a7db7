# Approach directions uniform over a spherical cap above the object; the TCP faces the object centre.
defaults:
  - /schema/sampler/hemisphere@_here_
  - _self_

polar_min_deg: 0.0        # 0 = straight down
polar_max_deg: 60.0       # steeper side approaches put the lower finger into the ground
distance: 0.15            # m, TCP start distance from the object centre
orientation_noise: 0.1    # rad, Gaussian std on roll, pitch and yaw (the report's value)

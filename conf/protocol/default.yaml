# The report's protocol at physical speeds: approach, close, lift to 0.35 m, hold 3 s.
# Success: the object stays within max_distance of the TCP for the whole hold and off the ground.
approach_depth: -0.01   # m past the object centre where the TCP stops (negative: short of it)
approach_speed: 0.15    # m/s
lift_speed: 0.2         # m/s
angular_speed: 1.0      # rad/s
close_duration: 0.6     # s
lift_height: 0.35       # m, TCP height above the ground after lifting
hold_duration: 3.0      # s (720 steps at 240 Hz)
max_distance: 0.35      # m, the report's rule
check_interval: 0.1     # s between hold checks; a drop ends the trial early

# The report's protocol at physical speeds: approach, close, lift to 0.35 m, hold 3 s.
# Success: the object stays within max_distance of the TCP for the whole hold and off the ground.
approach_depth: null    # m past the object centre where the TCP stops (negative: short of it); null: the object's
approach_speed: 0.15    # m/s
lift_speed: 0.2         # m/s
angular_speed: 1.0      # rad/s
ramp_duration: 0.25     # s over which each motion speeds up from rest and slows down to it (0: at once)
close_duration: 0.6     # s
lift_height: 0.35       # m, TCP height above the ground after lifting
hold_duration: 3.0      # s (720 steps at 240 Hz)
max_distance: 0.35      # m, the report's rule
check_interval: 0.1     # s between hold checks; a drop ends the trial early
min_contacts: 0         # gripper links that must touch the object at the end (0: the report's rule)
stop_at_ground: true    # a guarded approach: halt where the hand touches the ground
collision_displacement: 0.01   # m the object may be pushed during the approach before it is a collision
collision_depth: 0.002  # m the hand may press into the ground before it is a collision
shake_duration: 0.0     # s; > 0 shakes the hand after the hold (see protocol=shake)
shake_amplitude: 0.03   # m
shake_angle: 0.075      # rad
shake_frequency: 2.0    # Hz
max_object_speed: 5.0   # m/s; faster means the simulation misbehaved (outcome unstable)
max_penetration: 0.01   # m; deeper contact means the same
# Shortcuts, each on by default only where it changed no more labels than chaos does (2000 grasps per seed
# combination against the full protocol: docs/results.md, "Protocol shortcuts").
quiescent_hold: true    # end the hold once the object has been at rest in the hand for quiescent_window (false: hold it all)
quiescent_window: 0.5   # s
quiescent_speed: 0.01   # m/s: at rest = moved less than this x the window (5 mm) in the hand ...
quiescent_angular_speed: 0.2  # rad/s: ... and turned less than this x the window (0.1 rad)
free_space_approach: false  # true: put the hand, unsimulated, through the approach where nothing is within the margin
                            # (off: it changes more labels than chaos and saves little CPU)
free_space_margin: 0.02 # m of clearance to the object and the ground from which the approach is simulated

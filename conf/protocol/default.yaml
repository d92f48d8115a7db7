# The report's protocol at physical speeds: approach, close, lift to 0.35 m, hold up to 3 s (ending once the object
# rests in the hand). Success: the object stays within max_distance of the TCP for the whole hold and off the ground.
# Every key is the declared default (graspexp.sim.trial.GraspProtocol; docs/reference/config.md).

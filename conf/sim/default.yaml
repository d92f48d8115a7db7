# PyBullet solver settings: 240 Hz, 50 iterations, global CFM, deterministic contact pairs, friction anchors; every
# key is the declared default (graspexp.sim.world.PhysicsSettings). sim.gui=true opens the GUI and paces trials in
# real time.

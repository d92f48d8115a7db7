# PyBullet solver settings. gui=true opens the GUI and paces trials in real time.
time_step: 0.004166666666666667   # s (240 Hz)
solver_iterations: 50
global_cfm: 0.001
deterministic_overlapping_pairs: true
friction_anchors: true            # sticking contacts stay where they touched: no creep by solver drift
gravity: -9.81                    # m/s^2
settle_duration: 1.0              # s the object settles before the first trial
gui: false

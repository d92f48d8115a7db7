# A parallel jaw generated from these dimensions alone (no URDF needed): box fingers on a box palm. The URDF is
# written to cache_dir and kept with the run as gripper.urdf. finger_depth is finger_length; it closes along TCP y.
type: parallel_jaw
name: parallel_jaw
max_opening: 0.085        # m between the pads fully open
finger_length: 0.05       # m along the approach
finger_width: 0.02        # m across the closing direction
finger_thickness: 0.01    # m along the closing direction
palm_size: null           # m (x, y, z); null: finger width + 1 cm, the open fingers' span + 1 cm, 3 cm
palm_mass: 0.5            # kg
finger_mass: null         # kg; null: enough for PyBullet's position motor to press with twice finger_force
pad_friction: 1.0         # Bullet multiplies it by the object's: 1.0 x 1.0
spinning_friction: 0.1    # x the object's 0.1 = 0.01 m of torsional friction
contact_stiffness: null   # N/m: soft pads (with contact_damping; 2500 and 30 sink about 2 mm under the 20 N grip);
contact_damping: null     # N s/m  null: rigid. Soft pads help on the duck, not the cube (docs/results.md, "Soft pads")
finger_force: 20.0        # N per finger
finger_speed: 0.1         # m/s
base_force: 100.0         # N
tcp_from_tip: null        # m; null: half the finger length
cache_dir: ${paths.outputs}/assets
couple_fingers: false               # true: the fingers move as one (a gear constraint), as a single motor drives them

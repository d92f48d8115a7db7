# Rubber duck from pybullet_data (convex decomposition); it stands on its bottom only with roll pi/2.
type: urdf_object
name: duck
urdf: duck_vhacd.urdf
scale: 1.0
mass: 0.1            # kg
lateral_friction: 1.0  # Bullet multiplies it by the gripper's: 1.0 x 1.0
spinning_friction: 0.1  # x the pads' 0.1 = 0.01 m of torsional friction: a pinched object does not pivot out freely
rest_rpy: [1.5707963, 0.0, 0.0]
approach_depth: -0.025   # m past the centre where a grasp stops; 2.5 cm short: label flips under a 1 mm nudge fell from 16 % to 4 % for the PR2
symmetry: 1        # no rotational symmetry (features=symmetric folds grasp angles by it)

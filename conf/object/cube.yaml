# 5 cm cube from pybullet_data.
type: urdf_object
name: cube
urdf: cube_small.urdf
scale: 1.0
mass: 0.1            # kg
lateral_friction: 1.0  # Bullet multiplies it by the gripper's: 1.0 x 1.0
spinning_friction: 0.1  # x the pads' 0.1 = 0.01 m of torsional friction: a pinched object does not pivot out freely
rest_rpy: [0.0, 0.0, 0.0]
approach_depth: -0.01   # m past the centre where a grasp stops; 1 cm short of the centre: the pads still cover the cube's upper half
symmetry: 4        # the same every 90 degrees about its vertical (features=symmetric folds grasp angles by it)

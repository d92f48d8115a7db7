# Rubber duck from pybullet_data (convex decomposition); it stands on its bottom only with roll pi/2.
type: urdf_object
name: duck
urdf: duck_vhacd.urdf
scale: 1.0
mass: 0.1            # kg
lateral_friction: 1.0
rest_rpy: [1.5707963, 0.0, 0.0]

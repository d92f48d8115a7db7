# Any mesh file (OBJ, STL, PLY) as an object: object=mesh object.mesh=PATH [object.scale=S object.mass=M]. Collision
# by convex decomposition (cached under cache_dir by the mesh's content), inertia from the mesh at uniform density.
type: mesh_object
name: mesh           # set object.name=... to tell runs of different meshes apart
mesh: ???            # the mesh file: a path, or relative to assets/ or pybullet_data
scale: 1.0           # the mesh's units to m
mass: 0.1            # kg
decomposition: coacd # coacd | vhacd (PyBullet's V-HACD) | hull (one convex hull)
decomposition_options: null # the method's keyword arguments (coacd.run_coacd's, pybullet.vhacd's); null: coacd
                             # with threshold 0.1, vhacd with its own defaults
lateral_friction: 1.0
spinning_friction: 0.1
rest_rpy: null       # found: dropped in a random orientation from rest_seed, settled until at rest
rest_seed: 0
approach_depth: null # a fifth of its height at rest, short of the centre
symmetry: 1
cache_dir: ${paths.outputs}/assets

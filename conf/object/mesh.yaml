# Any mesh file (OBJ, STL, PLY) as an object: object=mesh object.mesh=PATH [object.scale=S object.mass=M]. Collision
# by convex decomposition (cached under paths.assets by the mesh's content), inertia from the mesh at uniform density.
# Set object.name=... to tell runs of different meshes apart.
defaults:
  - /schema/object/mesh_object@_here_
  - _self_

mesh: ???            # the mesh file: a path, or relative to assets/ or pybullet_data

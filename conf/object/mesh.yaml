# Any mesh file (OBJ, STL, PLY) as an object: object=mesh object.mesh=PATH [object.scale=S object.mass=M]. Collision
# by convex decomposition (cached under cache_dir by the mesh's content), inertia from the mesh at uniform density.
defaults:
  - /schema/object/mesh_object@_here_
  - _self_

name: mesh           # set object.name=... to tell runs of different meshes apart
mesh: ???            # the mesh file: a path, or relative to assets/ or pybullet_data
cache_dir: ${paths.outputs}/assets

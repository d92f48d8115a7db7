# Every OBJ, STL and PLY file in a folder (a downloaded YCB set, say) as one set: object=mesh_folder
# object.folder=PATH [object.scale=S]. Each member is simulated as object=mesh object.mesh=FILE alone would be.
defaults:
  - /schema/object/mesh_folder@_here_
  - _self_

folder: ???

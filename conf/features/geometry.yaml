# The object's surface near the hand, for models that score grasps on objects they never saw: 11 scalars (the
# object's width and centring between the fingers, the surface between them and in each open finger, how the
# contacts' normals face the fingers, the nearest point along the approach, the TCP's height, the approach's
# angle to the vertical, the closing axis' tilt) and three occupancy images of resolution x resolution cells.
# Reads each object's surface from surfaces/<object>.npz beside the dataset.
defaults:
  - /schema/features/geometry@_here_
  - _self_

# Antipodal pairs on the camera's cloud (needs a camera, e.g. camera=side): a cloud point, a ray into the object
# inside the friction cone, and the nearest cloud point on that ray whose normal faces along it; kept and turned
# into a candidate as antipodal does. Nothing the camera did not see picks a grasp.
defaults:
  - /schema/sampler/view_antipodal@_here_
  - _self_

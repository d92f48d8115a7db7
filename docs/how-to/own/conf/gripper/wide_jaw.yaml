# A parallel jaw that opens 12 cm (the wide_jaw type of docs/how-to/own/my_components.py).
defaults:
  - /schema/gripper/wide_jaw@_here_
  - _self_

finger_force: 25.0        # N

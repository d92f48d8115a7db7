# @package _global_
# experiment=clutter with debug=small: 6 training tables of 3 of 6 training objects, 3 tables of 3 test objects per
# planner.
object:
  limit: 6
collect:
  tables: 6
  num_grasps: 10
scene:
  objects: 3
declutter:
  rounds: 3
  candidates: 8

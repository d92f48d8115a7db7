# @package _global_
# experiment=clutter with debug=small: 4 training tables of 3 of 6 training objects (debug=small's 40 candidates
# each), 3 tables of 3 test objects per planner.
object:
  limit: 6
collect:
  tables: 4
scene:
  objects: 3
declutter:
  rounds: 3
  candidates: 8

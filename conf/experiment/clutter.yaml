# @package _global_
# The declutter benchmark of VGN and GIGA, for the Franka hand and the PR2, packed and pile, in one command:
#   python run.py experiment=clutter
# Each job collects collect.num_grasps candidates drawn on one noisy side view (GIGA's camera and noise) of each of
# 100 tables (its own kind, packed or pile) of 5 of pybullet_data's 100 training objects, each tried among its
# neighbours, trains a geometry model on the tables' views, then clears 100 tables of 5 test objects with it, with the
# sampler's random candidate and with a top-down grasp at the highest point: GSR and DR per planner, a table per round.
# collect.tables=0 trains on the objects alone instead (docs/results.md compares the two).
# debug=small makes it a run of minutes: 4 training tables and 3 rounds of 3 objects.
defaults:
  - _self_
  - optional clutter_scale@_global_: ${debug}
  - override /object: random_set
  - override /features: geometry
  - override /sampler: view_antipodal
  - override /camera: side
  - override /scene: packed
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: panda,two
      scene: packed,pile
stage: clutter
camera:
  noise: dex
object:
  split: train
  limit: 100
features:
  source: view
classifier:
  params:
    n_estimators: 100
collect:
  tables: 100
  num_grasps: 20
  resume: true
declutter:
  objects: {split: test, limit: null}
report:
  after_sweep: true

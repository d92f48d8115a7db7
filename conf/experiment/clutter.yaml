# @package _global_
# The declutter benchmark of VGN and GIGA, for the Franka hand and the PR2, packed and pile, in one command:
#   python run.py experiment=clutter
# Each job collects collect.num_grasps candidates drawn on one noisy side view (GIGA's camera and noise) of each of
# 100 of pybullet_data's training objects alone, trains a geometry model on the views, then clears 100 tables of 5 test
# objects with it, with the sampler's random candidate and with a top-down grasp at the highest point: GSR and DR per
# planner, a table per round. The pile job takes the packed job's collection (collect.resume): the same trials.
# debug=small makes it a run of minutes: 6 training objects, 3 tables of 3 objects.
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
  num_grasps: 20
  resume: true
declutter:
  objects: {split: test, limit: null}
report:
  after_sweep: true

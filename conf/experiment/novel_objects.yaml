# @package _global_
# Grasps on objects the model has never seen, for the Franka hand and the PR2, in one command:
#   python run.py experiment=novel_objects
# Each hand collects collect.num_grasps antipodal candidates on each of 300 of pybullet_data's training objects
# (random_urdfs whose index does not end in 0), trains a geometry model (features=geometry) and its pose-only
# baseline with folds grouped by object, and evaluates both on evaluate.num_grasps fresh candidates of each of the
# 100 test objects (index ending in 0): ROC AUC, top-1 success against a random pick and the oracle, per object
# (objects.csv), a learning curve over 10 to 300 training objects, and the first-ranked grasp on eight of them.
# Then the report compares the two hands. A multirun by itself. debug=small makes it a run of minutes: 6 training
# objects and 4 test objects, with debug's grasps, hold and sampler.
defaults:
  - _self_
  - optional novel_objects_scale@_global_: ${debug}
  - override /object: random_set
  - override /features: geometry
  - override /sampler: antipodal
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: panda,two
object:
  split: train
  limit: 300
classifier:
  params:
    n_estimators: 100   # a geometry model reads 119 columns of thousands of grasps: its figures are at 100 trees
collect:
  num_grasps: 20
evaluate:
  num_grasps: 40
  objects: {split: test, limit: null}
  learning_curve: [10, 30, 100, 300]
report:
  after_sweep: true

# @package _global_
# The seed experiment: both grippers on both objects, then the report comparing them, in one command:
#   python run.py experiment=seed_report
# A multirun by itself (no -m needed). The classifier is the default random forest: the report's four tree shapes
# with 50 trees each, whose held-out figures match the report's forest sizes (classifier=random_forest_report)
# within their own spread, with 200 trees to fit per tuning instead of 1400.
# Two jobs run side by side (hydra/launcher=side_by_side), each with its share of the cores for `auto` worker and
# training processes: on 2 cores each job simulates and trains in its own process, with no pool to start.
# hydra/launcher=basic runs them one after another, each with every core. The longest job (three-duck) goes first,
# so the two cores finish together: three-duck then two-cube on one, three-cube then two-duck on the other.
# The held-out estimate is 5 folds x 2 repeats, not the default 3: on these 250 grasps each mean stays within its
# std of 3 repeats' and the final model is the same, with two thirds of the fits (docs/benchmarks.md, "A whole
# study"); train.repeats=3 gives the default's.
defaults:
  - override /hydra/launcher: side_by_side

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: three,two
      object: duck,cube

train:
  repeats: 2

report:
  after_sweep: true

# @package _global_
# The seed experiment: both grippers on both objects, then the report comparing them, in one command:
#   python run.py experiment=seed_report
# A multirun by itself (no -m needed). The classifier is the default random forest: the report's four tree shapes
# with 100 trees each, whose held-out figures match the report's forest sizes (classifier=random_forest_report)
# within their own spread, with 400 trees to fit per tuning instead of 1400. hydra/launcher=joblib runs the four
# jobs in parallel.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: two,three
      object: cube,duck

report:
  after_sweep: true

# @package _global_
# The seed experiment: both grippers on both objects, then the report comparing them, in one command:
#   python run.py experiment=seed_report
# A multirun by itself (no -m needed); add hydra/launcher=joblib to run the four jobs in parallel.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: two,three
      object: cube,duck

report:
  after_sweep: true

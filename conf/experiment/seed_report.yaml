# @package _global_
# The seed experiment: both grippers on both objects, then the report comparing them, in one command:
#   python run.py experiment=seed_report
# A multirun by itself (no -m needed); add hydra/launcher=joblib collect.workers=1 train.n_jobs=1 to run the four jobs in parallel.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: two,three
      object: cube,duck

report:
  after_sweep: true

classifier:   # the report's four random-forest settings exactly (its table 1), forest sizes included
  grid:
    - {n_estimators: [100], max_depth: [10], min_samples_split: [2], min_samples_leaf: [1]}
    - {n_estimators: [500], max_depth: [30], min_samples_split: [10], min_samples_leaf: [5]}
    - {n_estimators: [500], max_depth: [20], min_samples_split: [7], min_samples_leaf: [6]}
    - {n_estimators: [300], max_depth: [40], min_samples_split: [10], min_samples_leaf: [3]}

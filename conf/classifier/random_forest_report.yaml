# The seed report's four random-forest settings exactly (its table 1), forest sizes included: 100, 500, 500 and
# 300 trees. On the four seed datasets their held-out figures match random_forest's (the same tree shapes, 50
# trees each) within their own spread, at 7 times the trees (docs/benchmarks.md, "Training").
#   python run.py experiment=seed_report classifier=random_forest_report
defaults:
  - /schema/classifier/random_forest@_here_
  - _self_

params:
  n_estimators: 100
  n_jobs: 1
grid:
  - {n_estimators: [100], max_depth: [10], min_samples_split: [2], min_samples_leaf: [1]}
  - {n_estimators: [500], max_depth: [30], min_samples_split: [10], min_samples_leaf: [5]}
  - {n_estimators: [500], max_depth: [20], min_samples_split: [7], min_samples_leaf: [6]}
  - {n_estimators: [300], max_depth: [40], min_samples_split: [10], min_samples_leaf: [3]}

# scikit-learn RandomForestClassifier, tuned by its out-of-bag votes (train.tuning). The grid's candidates are the four tree
# shapes the report tuned (its table 1), each with 50 trees: on the seed study's 250 grasps 100 trees gave the
# same held-out and fresh-grasp figures within their spread at twice the cost, and the report's 300 and 500 the
# same at 6-10 times (classifier=random_forest_report has them exactly; docs/benchmarks.md, "Training").
# Widen it with e.g. classifier.grid=[{n_estimators:[100,300],max_depth:[10,null]}].
defaults:
  - /schema/classifier/random_forest@_here_
  - _self_

params:
  n_estimators: 50
  n_jobs: 1
grid:
  - {max_depth: [10], min_samples_split: [2], min_samples_leaf: [1]}
  - {max_depth: [30], min_samples_split: [10], min_samples_leaf: [5]}
  - {max_depth: [20], min_samples_split: [7], min_samples_leaf: [6]}
  - {max_depth: [40], min_samples_split: [10], min_samples_leaf: [3]}

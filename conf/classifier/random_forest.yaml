# scikit-learn RandomForestClassifier, tuned by its out-of-bag votes (train.tuning). The grid's candidates are the four tree
# shapes the report tuned (its table 1), each with 100 trees: the report's 300 and 500 gave the same
# held-out figures on 250 grasps at 3-5 times the cost (classifier=random_forest_report has them exactly).
# Widen it with e.g. classifier.grid=[{n_estimators:[100,300],max_depth:[10,null]}].
defaults:
  - /schema/classifier/random_forest@_here_
  - _self_

params:
  n_estimators: 100
  n_jobs: 1
grid:
  - {max_depth: [10], min_samples_split: [2], min_samples_leaf: [1]}
  - {max_depth: [30], min_samples_split: [10], min_samples_leaf: [5]}
  - {max_depth: [20], min_samples_split: [7], min_samples_leaf: [6]}
  - {max_depth: [40], min_samples_split: [10], min_samples_leaf: [3]}

# @package _global_
# The best settings found for issue 5, on the four seed combinations, then the report, in one command:
#   python run.py experiment=best            (add hydra/launcher=joblib executor.workers=1 train.n_jobs=1 for parallel jobs)
# Measured (README, "Measured results"): 2000 grasps per combination, 400 fresh ones; the symmetric
# features (the cube's quarter-turn symmetry folded out) with boosted trees sized for 2000 rows, both labels
# weighed equally (most grasps succeed: down-sampling the successes would throw data away), tuned by log
# loss, estimated on the report's three stratified splits (nested: 5-fold repeated k-fold costs 5x more here).
defaults:
  - override /features: symmetric
  - override /classifier: hist_gradient_boosting

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: two,three
      object: cube,duck

collect:
  num_grasps: 2000
evaluate:
  num_grasps: 400

classifier:
  params:
    class_weight: balanced   # failures weigh as much as successes: most grasps now succeed
    max_iter: 300
    early_stopping: false
  grid:
    - {learning_rate: [0.05, 0.1], max_leaf_nodes: [15, 31], min_samples_leaf: [10, 20], l2_regularization: [0.0, 1.0]}

train:
  scheme: splits
  scoring: neg_log_loss
  balance: false

report:
  after_sweep: true

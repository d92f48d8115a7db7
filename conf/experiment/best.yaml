# @package _global_
# The best settings found for issue 5, on the four seed combinations, then the report, in one command:
#   python run.py experiment=best            (add hydra/launcher=joblib collect.workers=1 train.n_jobs=1 for parallel jobs)
# Defaults until measured on a quiet machine: the grasp features with boosted trees, trained on the
# natural label mix, tuned by log loss, estimated by 5-fold cross-validation repeated 5 times.
defaults:
  - override /features: grasp
  - override /classifier: hist_gradient_boosting

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      gripper: two,three
      object: cube,duck

train:
  scheme: repeated_kfold
  outer_folds: 5
  repeats: 5
  scoring: neg_log_loss
  balance: false

report:
  after_sweep: true

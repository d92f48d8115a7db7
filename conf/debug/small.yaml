# @package _global_
# A small run to try things, whatever the gripper, object, sampler and classifier: 40 grasps, 10 fresh ones, a 0.5 s
# hold, one process, one tuning candidate, 2 folds x 1 repeat.
#   python run.py debug=small
# It makes a run small and changes nothing of what is studied: the sampler is the run's own. A hand and object that
# rarely fail (the PR2 on the duck: 1 failure in 40) give too few of one label to train on: the train stage says so;
# sampler=hemisphere_wide fails often, and the tests take it. The one tuning candidate is the classifier's own params.
# The held-out estimate is 2 stratified folds, once (train.outer_folds, train.repeats: not the default 5 folds x 3
# repeats; with one repeat the train/*_std metrics are 0), each training part tuned on 2 inner folds (train.cv_folds).
collect:
  num_grasps: 40
  progress: false
executor:
  workers: 1            # in this process
evaluate:
  num_grasps: 10
protocol:
  hold_duration: 0.5
train:
  outer_folds: 2
  repeats: 1
  splits: 2             # under train.scheme=splits: 2 splits, not 3
  cv_folds: 2
  n_jobs: 1
classifier:
  grid:
    - {}

# graspexp: one job = collect grasps, train a classifier, evaluate it on fresh simulated grasps.
defaults:
  - paths: default
  - gripper: three
  - object: duck
  - sampler: hemisphere
  - classifier: random_forest
  - protocol: default
  - sim: default
  - _self_
  - optional experiment: null

seed: 0
stage: all            # all | collect | train | evaluate

collect:
  num_grasps: 250     # the report's dataset size per combination
  workers: 1
  progress: true

train:
  dataset: null       # path to a dataset.parquet/.csv; null: this run's own
  splits: 3           # stratified train/test splits, as in the report
  test_size: 0.2
  cv_folds: 3         # GridSearchCV folds on each split's training part
  balance: true       # down-sample the majority label (seeded)
  n_jobs: 1           # processes for the grid search

evaluate:
  num_grasps: 100     # fresh grasps, from a seed stream collection never uses
  model: null         # path to model.skops or an MLflow models:/ or runs:/ URI; null: this run's

tracking:
  enabled: true
  uri: sqlite:///${paths.outputs}/mlflow.db
  experiment: graspexp
  artifact_root: ${paths.outputs}/mlartifacts   # for new experiments on a local store

hydra:
  run:
    dir: ${paths.runs}/${now:%Y-%m-%d_%H-%M-%S}_${gripper.name}-${object.name}
  sweep:
    dir: ${paths.multirun}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${gripper.name}-${object.name}
  job:
    chdir: false

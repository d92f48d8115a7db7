# graspexp: one job = collect grasps, train a classifier, evaluate it on fresh simulated grasps.
defaults:
  - paths: default
  - gripper: three
  - object: duck
  - sampler: hemisphere
  - features: pose
  - classifier: random_forest
  - protocol: default
  - sim: default
  - report: default
  - _self_
  - optional experiment: null
  - optional debug: null       # debug=small: a run of seconds
  - override hydra/callbacks: mlflow_sweep   # a multirun = one MLflow parent run, its jobs children

seed: 0
stage: all            # all | collect | train | evaluate | audit | report | replay

collect:
  num_grasps: 250     # the report's dataset size per combination
  workers: auto       # worker processes, or auto (one per core); the dataset is the same for any count
  progress: true
  resume: false       # true: take the finished chunks (collected and fresh grasps) of the latest run with this
                      # scene under outputs/; or a run directory
  perturbations: 0    # K > 0: K extra trials per grasp with its pose nudged -> robustness column
  perturb_position_std: 0.005   # m per axis
  perturb_rotation_std: 0.05    # rad
  sampling: random    # random: grasp ids 0 to num_grasps-1 | active: rounds spend num_grasps where the classifier
                      # is least sure (see active:); fresh evaluation grasps are random either way
  coverage_reference: null  # a dataset file or a folder of them (e.g. other samplers' runs): collect/coverage is the
                      # share of its successful grasps (this gripper and object) within 15 mm-or-degrees of one of ours

active:               # collect.sampling=active
  initial: 400        # random grasps (ids 0 to initial-1) before the first model
  batch: 200          # grasps simulated per round: the candidates whose predicted success is nearest 0.5
  candidates: 10      # candidates per grasp a round takes, scored by their expected poses (not simulated)

train:
  dataset: null       # path to a dataset.parquet/.csv; null: this run's own
  scheme: repeated_kfold  # held-out estimate: repeated_kfold | splits (the report's stratified train/test splits)
  outer_folds: 5      # repeated_kfold: stratified folds per repeat (each row held out once per repeat)
  repeats: 3          # repeated_kfold: repeats, each a new shuffle; mean and std are over them
  splits: 3           # splits: stratified train/test splits, as in the report
  test_size: 0.2      # splits: the held-out share of each
  tuning: auto        # how a training part's candidates are scored: cv (cv_folds inner folds) | oob (a bagged
                      # forest's out-of-bag predictions: one fit per candidate) | auto (oob for random_forest, else cv)
  cv_folds: 3         # inner folds tuning each training part (tuning=cv), and a tuned decision threshold
  scoring: neg_log_loss  # the tuning score: neg_log_loss, neg_brier_score, roc_auc, average_precision, accuracy, ...
  balance: true       # down-sample the majority label of each training part (seeded); held-out parts keep their mix
  n_jobs: auto        # processes for the tuning fits, or auto (one per core); the model is the same for any count
  target: success     # success (the trial's label) | robust (robustness >= robust_threshold)
  robust_threshold: 0.8
  decision_threshold: default  # default (the classifier's own labels) | tuned (the cut with the best balanced accuracy on the inner folds)

evaluate:
  num_grasps: 100     # fresh grasps, from a seed stream collection never uses
  model: null         # path to model.skops or an MLflow models:/ or runs:/ URI; null: this run's
  top_k: 10           # planning: the simulated success rate of the k grasps ranked most likely to succeed
  top_fraction: 0.1   # ... and of the top 10 % of them
  importance_repeats: 10  # shuffles per feature for the permutation importance

audit:                # stage=audit: re-execute a sample of a dataset's grasps in fresh processes
  dataset: null       # path to a dataset.parquet; null: this run's own
  grasps: 100         # how many rows to re-execute (a seeded sample)
  perturbations: 3    # nudged re-executions per grasp and level, each counted
  levels:             # Gaussian std of the nudge: 1 mm / 1 degree, and 0.01 mm / 0.01 degree (pure chaos)
    - {position_std: 0.001, rotation_std: 0.017453}
    - {position_std: 0.00001, rotation_std: 0.00017453}

render:               # pictures of trials, rendered in this process after the collection (TinyRenderer, no GPU)
  enabled: true       # false: no grasps_eval.png, grasps_3d_train.png, grasps_3d_eval.png
  width: 320          # px per frame
  height: 240
  grasps: 4           # grasps_eval.png: the k fresh grasps ranked most likely to succeed, the k most confidently wrong

replay:               # stage=replay: one stored grasp again, in the GUI (sim.gui=true) or filmed into grasp_<id>.gif
  dataset: null       # a run's dataset.parquet (collected grasps) or evaluation.parquet (fresh ones)
  grasp_id: null      # its grasp_id there
  format: gif         # gif | mp4 (needs imageio's ffmpeg plugin: pip install imageio-ffmpeg)
  fps: 15             # film frames per simulated second, played back in real time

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
    name: run       # the job's log is run.log, whichever module holds the task function
    chdir: false

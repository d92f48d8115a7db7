# graspexp: one job = collect grasps, train a classifier, evaluate it on fresh simulated grasps.
# Every key and its default come from the settings' declarations (the schema first in the list below); this file
# and each option carry only what differs. All of them: docs/reference/config.md.
defaults:
  - settings_schema
  - paths: default
  - gripper: three
  - object: duck
  - sampler: hemisphere
  - camera: none
  - scene: single
  - features: pose
  - classifier: random_forest
  - executor: processes
  - protocol: default
  - sim: default
  - report: default
  - _self_
  - optional experiment: null
  - debug: none               # debug=small: a run of seconds
  - override hydra/callbacks: [warm_workers, mlflow_sweep]   # a multirun: joblib workers warmed, one MLflow parent run

seed: 0
stage: all            # all | collect | train | evaluate | audit | report | replay | declutter | clutter

tracking:
  uri: sqlite:///${paths.outputs}/mlflow.db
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

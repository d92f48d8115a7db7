# A joblib sweep's workers start, and import what a job runs on, while the launching process creates the MLflow
# store and composes the jobs (graspexp.launcher); the launcher then runs its jobs in them.
warm_workers:
  _target_: graspexp.launcher.WarmWorkers

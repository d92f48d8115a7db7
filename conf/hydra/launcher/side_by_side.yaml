# Two sweep jobs at a time on this machine, through hydra-joblib-launcher; each job's `auto` worker and training
# processes are its half of the cores (on 2 cores each job simulates and trains in its own process, no pool).
#   python run.py -m hydra/launcher=side_by_side gripper=two,three object=cube,duck
# More at once: hydra.launcher.n_jobs=4 (each job then a quarter of the cores).
defaults:
  - joblib

n_jobs: 2

# A pool of executor.workers spawned processes on this machine (auto: one per core; 1 runs in this process).
#   python run.py executor.workers=2
defaults:
  - /schema/executor/processes@_here_
  - _self_

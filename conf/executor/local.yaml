# Every trial in this process: no start-up, one simulation thread, as
# executor.workers=1 runs them (what debug=small and the tests use).
#   python run.py executor=local
defaults:
  - /schema/executor/local@_here_
  - _self_

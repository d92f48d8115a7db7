# Every filesystem root graspexp uses, relative to the directory run.py is started from: all under paths.outputs.
runs: ${paths.outputs}/runs
multirun: ${paths.outputs}/multirun

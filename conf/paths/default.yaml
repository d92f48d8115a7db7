# Every filesystem root graspexp uses, relative to the directory run.py is started from.
outputs: outputs
runs: ${paths.outputs}/runs
multirun: ${paths.outputs}/multirun

# Every filesystem root graspexp uses, relative to the directory run.py is started from, all under paths.outputs: the
# one place a path's default is said (a test moves them all with paths.outputs=X).
outputs: outputs
runs: ${paths.outputs}/runs
multirun: ${paths.outputs}/multirun
assets: ${paths.outputs}/assets   # files graspexp generates: loadable URDF copies, generated hands, decompositions

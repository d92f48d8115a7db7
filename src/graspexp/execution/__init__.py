"""Execution: how a collection's chunks of grasp trials run (here, in a process pool, on a Ray cluster), the chunk
store they are written to and resumed from, and the driver above every executor. Beside graspexp.sim, above it: the
workers build simulators from plain scene specs; the physics knows nothing of how it is run."""

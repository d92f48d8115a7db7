"""Timing: what collecting grasps, training, a whole study, the pictures and each executor cost (docs/benchmarks.md),
and the module the studies share with them (benchmarks.lab). Run from the repository root:
`python -m benchmarks.<name>`."""

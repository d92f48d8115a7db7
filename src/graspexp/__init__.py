"""graspexp: config-driven grasp planning experiments in PyBullet, tracked with MLflow."""

__version__ = "0.1.0"

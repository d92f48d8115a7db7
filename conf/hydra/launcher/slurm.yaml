# SLURM through hydra-submitit-launcher: one SLURM job per sweep job, submitted from the login node.
#   python run.py -m hydra/launcher=slurm gripper=two,three object=cube,duck executor.workers=4
# Set partition (and account or qos if your cluster asks for them, e.g. hydra.launcher.account=...) for yours.
defaults:
  - submitit_slurm

partition: cpu
timeout_min: 60          # per job; a 250 + 100 grasp job of the seed report takes minutes on 4 cores
cpus_per_task: 4         # match executor.workers to use them
mem_gb: 8
nodes: 1
tasks_per_node: 1
array_parallelism: 16    # jobs of the sweep running at once

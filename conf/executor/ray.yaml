# A Ray cluster (pip install -e ".[ray]"): with no address, Ray on this machine; executor.address=auto joins the
# cluster `ray start` runs here, ray://host:port one elsewhere (docs/how-to/ray-cluster.md).
#   python run.py object=random_set object.limit=100 executor=ray executor.address=auto
defaults:
  - /schema/executor/ray@_here_
  - _self_

# @package _global_
# No debugging: the run as configured (debug=small makes any run one of seconds, a preset one of minutes).

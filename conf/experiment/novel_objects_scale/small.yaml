# @package _global_
# experiment=novel_objects with debug=small: 6 training objects and 4 test objects.
object:
  limit: 6
evaluate:
  objects: {limit: 4}
  learning_curve: [2, 6]

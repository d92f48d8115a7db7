# scikit-learn HistGradientBoostingClassifier: boosted trees, strong on small tabular data. A fixed number
# of boosting rounds (no early stopping, so nothing is held out of the training part by chance).
defaults:
  - /schema/classifier/hist_gradient_boosting@_here_
  - _self_

params:
  max_iter: 200
  early_stopping: false
grid:                # one product grid (a list of them is searched as their union)
  - {learning_rate: [0.03, 0.1], max_leaf_nodes: [7, 15], min_samples_leaf: [10, 20], l2_regularization: [0.0, 1.0]}

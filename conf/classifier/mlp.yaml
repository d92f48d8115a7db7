# scikit-learn MLPClassifier behind a StandardScaler; L-BFGS, which suits a few hundred rows better than adam.
defaults:
  - /schema/classifier/mlp@_here_
  - _self_

params:
  solver: lbfgs
  max_iter: 2000
grid:                # one product grid (a list of them is searched as their union)
  - {hidden_layer_sizes: [[32], [64, 64]], alpha: [0.001, 0.01, 0.1, 1.0]}

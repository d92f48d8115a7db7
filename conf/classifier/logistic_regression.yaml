# scikit-learn LogisticRegression (L2), behind a StandardScaler: the linear baseline.
defaults:
  - /schema/classifier/logistic_regression@_here_
  - _self_

params:
  max_iter: 2000
grid:                # one product grid (a list of them is searched as their union)
  - {C: [0.01, 0.1, 1.0, 10.0, 100.0]}

# scikit-learn KNeighborsClassifier behind a StandardScaler: success as the share of similar grasps that held.
defaults:
  - /schema/classifier/knn@_here_
  - _self_

grid:                # one product grid (a list of them is searched as their union)
  - {n_neighbors: [5, 10, 20], weights: [uniform, distance]}

# scikit-learn SVC with an RBF kernel, behind a StandardScaler; graspexp sets probability=true (Platt
# scaling, seeded), since planning ranks grasps by predicted success probability.
defaults:
  - /schema/classifier/svm@_here_
  - _self_

params:
  kernel: rbf
grid:                # one product grid (a list of them is searched as their union)
  - {C: [0.3, 1.0, 3.0, 10.0, 30.0], gamma: [scale, 0.03, 0.1, 0.3]}

# scikit-learn RandomForestClassifier, tuned by GridSearchCV. The grid's candidates are the four
# settings the report tuned (its table 1); widen it with e.g. classifier.grid=[{n_estimators:[100,300]}].
type: random_forest
params:
  n_estimators: 300
  n_jobs: 1
grid:
  - {n_estimators: [100], max_depth: [10], min_samples_split: [2], min_samples_leaf: [1]}
  - {n_estimators: [500], max_depth: [30], min_samples_split: [10], min_samples_leaf: [5]}
  - {n_estimators: [500], max_depth: [20], min_samples_split: [7], min_samples_leaf: [6]}
  - {n_estimators: [300], max_depth: [40], min_samples_split: [10], min_samples_leaf: [3]}

"""Feature sets, classifiers, training and evaluation on real grasps: every classifier with every feature
set trains, saves, loads and evaluates; the held-out figures cannot flatter; the planning figures rank."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pybullet as pb
import pytest
from sklearn.base import clone
from sklearn.metrics import log_loss
from sklearn.model_selection import GridSearchCV, ParameterGrid, StratifiedKFold

from conftest import SMALL, compose_config, options, spec_of, validate
from graspexp.core.errors import ConfigError
from graspexp.core.geometry import quaternion_from_euler, rotation_matrices
from graspexp.core.settings import plain
from graspexp.dataset import MODEL_INPUT_COLUMNS, POSE_COLUMNS, QUATERNION_COLUMNS, usable_rows
from graspexp.execution.chunks import ChunkStore, fingerprint
from graspexp.execution.driver import simulate_grasps
from graspexp.learn.evaluation import EvaluateSettings, evaluate_model, feature_importance, save_evaluation, score_rows
from graspexp.learn.features import approach_angles, approach_directions, input_columns
from graspexp.learn.metrics import planning_metrics, roc_auc, top_k_success
from graspexp.learn.models import load_model, model_pipeline, save_model
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.learn.training import TrainSettings, balance_classes, train_classifier, tuned_params
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.sim.pose import Pose
from graspexp.sim.simulator import EVALUATE_STREAM
from graspexp.stages import run
from graspexp.stages.surfaces import described

# One candidate each, small enough for 40 grasps: the shipped grids are for a few hundred.
TINY_GRIDS = {
    "random_forest": [{"n_estimators": [10]}],
    "random_forest_report": [{"n_estimators": [10]}],
    "hist_gradient_boosting": [{"max_iter": [30], "min_samples_leaf": [3]}],
    "svm": [{"C": [1.0]}],
    "logistic_regression": [{"C": [1.0]}],
    "mlp": [{"hidden_layer_sizes": [[16]], "alpha": [0.1]}],
    "knn": [{"n_neighbors": [5]}],
}
# symmetric: of the cube; geometry: 11 scalars and three 6 x 6 images
FEATURE_COUNTS = {"pose": 6, "rotation": 9, "grasp": 16, "symmetric": 24, "geometry": 11 + 3 * 36}
FAST = TrainSettings(outer_folds=3, repeats=2, cv_folds=2, balance=False)
METRICS = {"accuracy", "balanced_accuracy", "precision", "recall", "f1", "roc_auc", "average_precision", "brier"}
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def grasps(tmp_path_factory: pytest.TempPathFactory) -> tuple[pd.DataFrame, pd.DataFrame]:
    """40 collected grasps (two-finger gripper, cube) and 24 fresh ones from the evaluation stream."""
    folder = tmp_path_factory.mktemp("grasps")
    cfg = compose_config([*SMALL, "stage=collect", "tracking.enabled=false", "collect.num_grasps=40"])
    run(cfg, folder)
    spec = spec_of(cfg)
    store = ChunkStore(folder / "chunks" / "fresh", fingerprint(spec, f"evaluate:{EVALUATE_STREAM}"))
    fresh = usable_rows(simulate_grasps(spec, list(range(24)), EVALUATE_STREAM, store))
    dataset = usable_rows(pd.read_parquet(folder / "dataset.parquet"))
    assert dataset["success"].nunique() == 2 and fresh["success"].nunique() == 2  # both labels, or nothing to learn
    # with the surface columns features=geometry reads, as the stages add them (the pose sets do not read them)
    return tuple(described(rows, feature_set("geometry"), folder, "train.dataset") for rows in (dataset, fresh))


HAND = HandGeometry(0.08, 0.03, (0.0, 1.0, 0.0))  # what a feature set of the geometry is given of a hand


def feature_set(features: str):
    """A feature set as the shipped config builds it for the cube (the grasps fixture's object)."""
    return FEATURES.build(compose_config([f"features={features}", "object=cube"]).features, rest_rpy=(0.0, 0.0, 0.0),
                          hand=HAND)


def tunable(classifier: str, features: str, seed: int = 0):
    cfg = compose_config([f"classifier={classifier}", f"features={features}", "object=cube"])
    return CLASSIFIERS.build({**plain(cfg.classifier), "grid": TINY_GRIDS[classifier]},
                             features=FEATURES.build(cfg.features, hand=HAND), seed=seed)


def test_every_classifier_has_a_tiny_grid() -> None:
    assert sorted(TINY_GRIDS) == options("classifier")
    shipped = {compose_config([f"classifier={name}"]).classifier.type for name in options("classifier")}
    assert sorted(shipped) == CLASSIFIERS.names()  # every registered classifier has a YAML option
    assert sorted(FEATURE_COUNTS) == options("features") == FEATURES.names()


# Every classifier on the default features, and every feature set with the default classifier: a feature set is
# the pipeline's first step and a classifier its last, so each is checked once rather than in every pairing.
PAIRINGS = sorted({(name, "pose") for name in options("classifier")} |
                  {("random_forest", name) for name in options("features")})


@pytest.mark.slow
@pytest.mark.parametrize("classifier, features", PAIRINGS)
def test_every_classifier_and_feature_set_trains_saves_and_evaluates(classifier: str, features: str, grasps,
                                                                     tmp_path: Path) -> None:
    dataset, fresh = grasps
    result = train_classifier(dataset, tunable(classifier, features), FAST, seed=0)
    assert {f"{name}_{stat}" for name in METRICS for stat in ("mean", "std")} <= set(result.metrics)
    assert result.metrics["passes"] == FAST.repeats and result.metrics["rows"] == len(dataset)
    # Every grasp is held out exactly once per repeat, never twice, never left out.
    for _, rows in result.held_out.groupby("held_out_pass"):
        assert sorted(rows["grasp_id"]) == sorted(dataset["grasp_id"])
    assert 0.0 <= result.metrics["roc_auc_mean"] <= 1.0

    # The saved model loads through the trusted-types check and predicts exactly as before.
    loaded = load_model(save_model(result.model, tmp_path / "model.skops"))
    assert sorted(set(input_columns(loaded[0]))) == sorted(set(input_columns(feature_set(features))))
    np.testing.assert_array_equal(loaded.predict_proba(fresh), result.model.predict_proba(fresh))
    scored = score_rows(loaded, fresh, fresh["success"])  # the model's own labels, however they are computed
    np.testing.assert_array_equal(scored["predicted"], loaded.predict(fresh).astype(bool))

    evaluation = evaluate_model(loaded, fresh, fresh["success"], fresh, EvaluateSettings(importance_repeats=2), seed=0)
    assert METRICS | {"majority_baseline", "top_k_success", "top_k_lift", "top_fraction_success"} <= set(
        evaluation.metrics)
    assert evaluation.metrics["top_k"] == 10 and evaluation.metrics["top_fraction_grasps"] == 3  # ceil(10 % of 24)
    assert len(evaluation.importance) == FEATURE_COUNTS[features]
    assert evaluation.importance["feature"].is_unique and evaluation.importance["importance_mean"].notna().all()


def perfect_fraction(n: int) -> int:
    return math.ceil(0.1 * n)


def test_a_constant_score_picks_at_the_base_rate_and_a_perfect_one_picks_only_successes(grasps) -> None:
    label = grasps[1]["success"].to_numpy()
    base = label.mean()
    constant = planning_metrics(label, np.full(len(label), 0.5), top_k=10, top_fraction=0.1)
    assert constant["top_k_success"] == pytest.approx(base) and constant["top_k_lift"] == pytest.approx(1.0)
    assert constant["top_fraction_success"] == pytest.approx(base)
    k = int(label.sum())  # as many as there are successes
    assert k >= perfect_fraction(len(label))
    perfect = planning_metrics(label, label.astype(float), top_k=k, top_fraction=0.1)
    assert perfect["top_k_success"] == 1.0 and perfect["top_fraction_success"] == 1.0
    assert perfect["top_k_lift"] == pytest.approx(1.0 / base)
    assert top_k_success(label, -label.astype(float), int((~label).sum())) == 0.0  # the worst ranking
    # One more than the successes: the pick must include a failure.
    assert top_k_success(label, label.astype(float), k + 1) == pytest.approx(k / (k + 1))


def test_ties_at_the_cut_do_not_depend_on_row_order() -> None:
    label = np.array([True, False, True, False, False, True])
    score = np.array([0.9, 0.5, 0.5, 0.5, 0.5, 0.1])  # the first is in; 1 of the 4 tied at 0.5 succeeds
    for order in (np.arange(6), np.arange(6)[::-1]):
        assert top_k_success(label[order], score[order], 3) == pytest.approx((1 + 2 * 0.25) / 3)


def quaternions(rpy: list[tuple[float, float, float]]) -> pd.DataFrame:
    rows = [(*rpy_, *pb.getQuaternionFromEuler(rpy_)) for rpy_ in rpy]
    frame = pd.DataFrame(rows, columns=["roll", "pitch", "yaw", *QUATERNION_COLUMNS])
    return frame.assign(rel_x=0.01, rel_y=-0.02, rel_z=0.03)


@pytest.mark.slow
@pytest.mark.parametrize("classifier", options("classifier"))
def test_the_first_candidate_of_every_shipped_grid_fits_and_saves(classifier: str, grasps, tmp_path: Path) -> None:
    # The grids as composed (OmegaConf lists inside): a value left as one in a model broke skops (mlp).
    dataset, fresh = grasps
    cfg = compose_config([f"classifier={classifier}", "features=grasp"])
    built = CLASSIFIERS.build(cfg.classifier, features=feature_set("grasp"), seed=0)
    first = {key: values[0] for key, values in built.grid[0].items()}
    model = built.pipeline.set_params(**first).fit(dataset, dataset["success"])
    loaded = load_model(save_model(model, tmp_path / "model.skops"))
    np.testing.assert_array_equal(loaded.predict_proba(fresh), model.predict_proba(fresh))


def test_symmetric_features_fold_a_quarter_turn_of_the_cube_but_not_an_eighth() -> None:
    frame = quaternions([(0.3, 2.6, 0.5)])
    turned = {}
    for name, angle in (("quarter", math.pi / 2), ("eighth", math.pi / 4)):
        position, orientation = pb.multiplyTransforms((0, 0, 0), pb.getQuaternionFromEuler((0, 0, angle)),
                                                      (0.01, -0.02, 0.03), frame.loc[0, QUATERNION_COLUMNS].tolist())
        turned[name] = pd.DataFrame([[*position, *orientation]], columns=["rel_x", "rel_y", "rel_z", *QUATERNION_COLUMNS])
    transformer = feature_set("symmetric")
    folded = {name: transformer.fit_transform(f)[0, 16:] for name, f in {"none": frame, **turned}.items()}
    np.testing.assert_allclose(folded["quarter"], folded["none"], atol=1e-5)  # pybullet maths in single precision
    assert np.abs(folded["eighth"] - folded["none"]).max() > 0.1
    assert feature_set("symmetric").fit_transform(frame).shape == (1, 24)


def test_angles_to_the_vertical_are_the_world_s_for_an_object_whose_frame_has_y_up() -> None:
    """The duck's own frame has y up (it rests with roll pi/2): a grasp from straight above is 0 degrees
    from the vertical and one from the side 90, in its features and in the approach map alike."""
    rest = tuple(compose_config(["object=duck"]).object.rest_rpy)
    at_rest = Pose.from_xyz_rpy((0.0, 0.0, 0.0), rest)
    # TCP z (the approach) straight down, then horizontal, in the world; in the duck's frame for the dataset
    in_object = [(at_rest.inverse() * Pose.from_xyz_rpy((0.0, 0.0, 0.0), rpy)).rpy for rpy in ((math.pi, 0.0, 0.0),
                                                                                             (0.0, math.pi / 2, 0.0))]
    frame = quaternions(in_object)
    features = FEATURES.build(compose_config(["features=grasp"]).features, rest_rpy=rest)  # as a job gives it
    names = list(features.fit(frame).get_feature_names_out())
    angles = features.transform(frame)[:, names.index("approach_angle")]
    np.testing.assert_allclose(angles, [0.0, math.pi / 2], atol=1e-6)
    polar, _ = approach_angles(approach_directions(frame), rest)  # what the approach map draws
    np.testing.assert_allclose(polar, [0.0, math.pi / 2], atol=1e-6)
    frame_z_polar = approach_angles(approach_directions(frame))[0][0]
    assert abs(frame_z_polar - math.pi / 2) < 1e-6  # measured from the duck's frame z, straight down is sideways


@pytest.mark.parametrize("features", ["rotation", "grasp", "symmetric"])
def test_rich_features_have_no_wrap_around(features: str) -> None:
    # Roll +pi and -pi are one rotation; so are q and -q.
    frame = quaternions([(math.pi, 0.4, -1.0), (-math.pi, 0.4, -1.0)])
    flipped = frame.copy()
    flipped[QUATERNION_COLUMNS] *= -1.0
    frames = [frame, flipped]
    transformer = feature_set(features)
    out = [transformer.fit_transform(f) for f in frames]
    np.testing.assert_allclose(out[0][0], out[0][1], atol=1e-12)
    np.testing.assert_allclose(out[0], out[1], atol=1e-12)
    assert out[0].shape == (2, FEATURE_COUNTS[features])
    pose = FEATURES.build({"type": "pose"}).fit_transform(frame)
    assert abs(pose[0, 3] - pose[1, 3]) == pytest.approx(2 * math.pi)  # the report's features see two far-apart grasps


def test_rotation_matrices_and_approach_directions_agree_with_pybullet() -> None:
    rng = np.random.default_rng(0)
    frame = quaternions([tuple(rng.uniform(-math.pi, math.pi, 3)) for _ in range(20)])
    expected = np.array([np.reshape(pb.getMatrixFromQuaternion(q), (3, 3))
                         for q in frame[QUATERNION_COLUMNS].to_numpy()])
    np.testing.assert_allclose(rotation_matrices(frame[QUATERNION_COLUMNS].to_numpy()), expected, atol=1e-12)
    # The approach map reads roll, pitch, yaw: the same TCP z axis.
    np.testing.assert_allclose(approach_directions(frame), expected[:, :, 2], atol=1e-12)


def test_quaternions_from_euler_angles_are_pybullet_s_to_the_bit() -> None:
    # The feature sets turn a rest orientation into a rotation without loading PyBullet; a trained model's
    # features must come out as they did when PyBullet computed them.
    rng = np.random.default_rng(1)
    for rpy in rng.uniform(-4.0, 4.0, size=(5000, 3)).tolist():
        assert quaternion_from_euler(rpy) == tuple(pb.getQuaternionFromEuler(rpy))


@pytest.mark.slow
def test_a_tuned_decision_threshold_moves_the_labels_not_the_probabilities(grasps, tmp_path: Path) -> None:
    dataset, fresh = grasps
    plain = train_classifier(dataset, tunable("logistic_regression", "grasp"), FAST, seed=0)
    tuned_settings = replace(FAST, decision_threshold="tuned")
    tuned = train_classifier(dataset, tunable("logistic_regression", "grasp"), tuned_settings, seed=0)
    assert "decision_threshold" not in plain.metrics
    cut = tuned.metrics["decision_threshold"]
    assert 0.0 < cut < 1.0 and cut != 0.5
    assert plain.best_params == tuned.best_params
    np.testing.assert_allclose(tuned.model.predict_proba(fresh), plain.model.predict_proba(fresh))
    probability = tuned.model.predict_proba(fresh)[:, 1]
    np.testing.assert_array_equal(tuned.model.predict(fresh), probability >= cut)
    assert (tuned.held_out["predicted"] != plain.held_out["predicted"]).any()  # the held-out labels use the cut too
    # It saves with skops' default trust, reads the same columns and evaluates like any model.
    loaded = load_model(save_model(tuned.model, tmp_path / "model.skops"))
    np.testing.assert_array_equal(loaded.predict(fresh), tuned.model.predict(fresh))
    evaluation = evaluate_model(loaded, fresh, fresh["success"], fresh, EvaluateSettings(importance_repeats=2), seed=0)
    assert (evaluation.scored["predicted"] == (evaluation.scored["predicted_probability"] >= cut)).all()
    assert len(evaluation.importance) == FEATURE_COUNTS["grasp"]


def test_held_out_parts_keep_the_natural_label_mix_when_training_parts_are_balanced(grasps) -> None:
    dataset = grasps[0]
    settings = TrainSettings(outer_folds=3, repeats=1, cv_folds=2, balance=True)
    result = train_classifier(dataset, tunable("random_forest", "pose"), settings, seed=0)
    assert result.held_out["label"].mean() == pytest.approx(dataset["success"].mean())
    assert result.metrics["rows_fitted"] == 2 * dataset["success"].value_counts().min()


def test_held_out_figures_do_not_flatter_a_model_of_noise(grasps) -> None:
    """Labels shuffled at random carry nothing to learn: the fitted forest still separates its own
    training rows, but its held-out ROC AUC stays near chance."""
    dataset = grasps[0].assign(success=np.random.default_rng(0).permutation(grasps[0]["success"].to_numpy()))
    settings = TrainSettings(repeats=3, cv_folds=2, balance=False)
    result = train_classifier(dataset, tunable("random_forest", "grasp"), settings, seed=0)
    scored = score_rows(result.model, dataset, dataset["success"])
    own = (scored["predicted"] == scored["label"]).mean()
    assert own > 0.9 and result.metrics["roc_auc_mean"] < 0.7 and result.metrics["accuracy_mean"] < own - 0.2


def test_the_report_splits_remain_an_option_and_training_is_deterministic(grasps) -> None:
    dataset = grasps[0]
    settings = TrainSettings(scheme="splits", splits=3, test_size=0.25, cv_folds=2, balance=False)
    first = train_classifier(dataset, tunable("svm", "grasp"), settings, seed=3)
    assert first.metrics["passes"] == 3
    assert first.held_out.groupby("held_out_pass").size().tolist() == [math.ceil(len(dataset) / 4)] * 3
    again = train_classifier(dataset, tunable("svm", "grasp"), settings, seed=3)
    assert again.metrics == first.metrics
    assert train_classifier(dataset, tunable("svm", "grasp"), settings, seed=4).metrics != first.metrics


# Forests of eight shapes whose scores differ on the 40 grasps: a tuning that picked wrongly would show.
FOREST_SHAPES = [{"n_estimators": [30], "max_depth": [1, 2, 3, None], "min_samples_leaf": [1, 6]}]


def forests(seed: int = 0):
    return CLASSIFIERS.build({**plain(compose_config([]).classifier), "grid": FOREST_SHAPES},
                             features=list(POSE_COLUMNS), seed=seed)


@pytest.mark.slow
@pytest.mark.parametrize("tuning", ["oob", "cv"])
def test_a_seed_gives_one_model_and_one_estimate_for_any_number_of_processes(grasps, tuning: str) -> None:
    dataset, fresh = grasps
    settings = replace(FAST, tuning=tuning, balance=True)
    one, two = (train_classifier(dataset, forests(), replace(settings, n_jobs=n), seed=0) for n in (1, 2))
    assert one.metrics == two.metrics and one.best_params == two.best_params
    pd.testing.assert_frame_equal(one.held_out, two.held_out)
    np.testing.assert_array_equal(one.model.predict_proba(fresh), two.model.predict_proba(fresh))
    # The final model: the chosen candidate fitted once to all usable rows (balanced, as every training part is).
    rows = balance_classes(dataset, dataset["success"], 0)
    chosen = clone(forests().pipeline).set_params(**{f"classifier__{k}": v for k, v in one.best_params.items()})
    chosen.fit(rows, rows["success"].to_numpy(dtype=bool))
    np.testing.assert_array_equal(one.model.predict_proba(fresh), chosen.predict_proba(fresh))


def test_inner_fold_tuning_picks_what_grid_search_picks(grasps) -> None:
    dataset = grasps[0]
    settings = replace(FAST, tuning="cv", balance=True)
    rows = balance_classes(dataset, dataset["success"], 0)
    search = GridSearchCV(forests().pipeline, forests().grid, scoring=settings.scoring,
                          cv=StratifiedKFold(settings.cv_folds, shuffle=True, random_state=0))
    search.fit(rows, rows["success"].to_numpy(dtype=bool))
    scores = sorted(search.cv_results_["mean_test_score"], reverse=True)
    assert scores[0] > scores[1] and len(set(scores)) > 4  # one best, and the candidates score apart
    assert tuned_params(forests(), dataset, settings, seed=0) == search.best_params_


@pytest.mark.slow
def test_out_of_bag_tuning_picks_the_forest_whose_out_of_bag_votes_score_best(grasps) -> None:
    dataset = grasps[0]
    rows = balance_classes(dataset, dataset["success"], 0)
    y = rows["success"].to_numpy(dtype=bool)
    candidates = list(ParameterGrid(forests().grid))
    losses = []
    for candidate in candidates:
        forest = clone(forests().pipeline).set_params(**candidate, classifier__oob_score=True).fit(rows, y)[-1]
        losses.append(log_loss(y, forest.oob_decision_function_[:, 1]))  # each row: the trees that never saw it
    assert sorted(losses)[0] < sorted(losses)[1]  # one best
    chosen = tuned_params(forests(), dataset, replace(FAST, tuning="oob", balance=True), seed=0)
    assert chosen == candidates[int(np.argmin(losses))]
    # auto: a forest that bootstraps is tuned out of bag
    assert tuned_params(forests(), dataset, replace(FAST, tuning="auto", balance=True), seed=0) == chosen


def test_planning_ranks_the_fresh_grasps_by_their_expected_poses(grasps) -> None:
    dataset, fresh = grasps
    model = train_classifier(dataset, tunable("hist_gradient_boosting", "grasp"), FAST, seed=0).model
    settings = EvaluateSettings(top_k=5, importance_repeats=2)
    recorded = evaluate_model(model, fresh, fresh["success"], fresh, settings, seed=0)
    assert recorded.metrics["ranking_roc_auc"] == recorded.metrics["roc_auc"]
    # Each grasp expected at the pose of the one before it: planning follows those, classification does not.
    others = fresh.iloc[np.roll(np.arange(len(fresh)), 1)].reset_index(drop=True)
    moved = evaluate_model(model, fresh, fresh["success"], others, settings, seed=0)
    planned = moved.scored["expected_probability"].to_numpy()
    np.testing.assert_array_equal(planned, np.roll(moved.scored["predicted_probability"].to_numpy(), 1))
    planning = planning_metrics(fresh["success"], planned, 5, 0.1)
    assert {key: moved.metrics[key] for key in planning} == planning
    assert planning["ranking_roc_auc"] != recorded.metrics["ranking_roc_auc"]
    unmoved = {key: value for key, value in recorded.metrics.items() if key not in planning}
    assert {key: value for key, value in moved.metrics.items() if key not in planning} == unmoved


def test_permutation_importance_scores_every_shuffle_as_shuffling_one_feature_alone_would(grasps) -> None:
    dataset, fresh = grasps
    model = train_classifier(dataset, tunable("random_forest", "grasp"), FAST, seed=0).model
    label = fresh["success"].to_numpy(dtype=bool)
    found = feature_importance(model, fresh, label, repeats=3, seed=5).set_index("feature")
    # One feature, one shuffle, one prediction at a time, with the orders the seed gives.
    features, classifier = model_pipeline(model)[0], model_pipeline(model)[1:]
    inputs = features.transform(fresh)
    rng = np.random.default_rng(5)
    orders = [rng.permutation(len(fresh)) for _ in range(3)]
    baseline = roc_auc(label, classifier.predict_proba(inputs)[:, 1])
    for j, name in enumerate(features.get_feature_names_out()):
        drops = []
        for order in orders:
            shuffled = inputs.copy()
            shuffled[:, j] = inputs[order, j]
            drops.append(baseline - roc_auc(label, classifier.predict_proba(shuffled)[:, 1]))
        assert found.loc[name, "importance_mean"] == pytest.approx(np.mean(drops), abs=1e-12)
        assert found.loc[name, "importance_std"] == pytest.approx(np.std(drops), abs=1e-12)
    assert found["importance_mean"].abs().max() > 0  # some feature matters to the forest


def test_evaluation_files_are_pngs_and_a_table(grasps, tmp_path: Path) -> None:
    dataset, fresh = grasps
    model = train_classifier(dataset, tunable("hist_gradient_boosting", "grasp"), FAST, seed=0).model
    evaluation = evaluate_model(model, fresh, fresh["success"], fresh, EvaluateSettings(importance_repeats=2), seed=0)
    paths = save_evaluation(evaluation, (0.0, 0.0, 0.0), "two-cube: fresh grasps", tmp_path)
    names = {path.name for path in paths}
    assert names == {"feature_importance.csv", "confusion_matrix_eval.png", "approach_map_eval.png",
                     "feature_importance_eval.png", "roc_curve_eval.png", "calibration_eval.png"}
    assert all(path.read_bytes().startswith(PNG) for path in paths if path.suffix == ".png")
    table = pd.read_csv(tmp_path / "feature_importance.csv")
    assert len(table) == FEATURE_COUNTS["grasp"] and list(table.columns) == ["feature", "importance_mean",
                                                                           "importance_std"]

    # Fresh grasps of one label: no ROC curve or calibration to draw, no ranking to spoil, no crash.
    one = fresh[fresh["success"]]
    single = evaluate_model(model, one, one["success"], one, EvaluateSettings(importance_repeats=2), seed=0)
    assert math.isnan(single.metrics["roc_auc"]) and single.metrics["majority_baseline"] == 1.0
    assert single.importance["importance_mean"].isna().all()
    (tmp_path / "one").mkdir()
    names = {path.name for path in save_evaluation(single, (0.0, 0.0, 0.0), "one label", tmp_path / "one")}
    assert "roc_curve_eval.png" not in names and "approach_map_eval.png" in names


@pytest.mark.slow
def test_a_richer_feature_set_runs_end_to_end_and_logs_its_figures(small_cfg, tmp_path: Path) -> None:
    import mlflow

    cfg = small_cfg("features=grasp", "classifier=hist_gradient_boosting",
                    "classifier.grid=[{max_iter:[30],min_samples_leaf:[3]}]", "collect.num_grasps=24",
                    "evaluate.num_grasps=12", "evaluate.importance_repeats=2", "train.repeats=1")
    metrics = run(cfg, tmp_path / "run")
    assert {"train/roc_auc_mean", "eval/brier", "eval/top_k_success", "eval/top_k_lift"} <= set(metrics)
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    (row,) = mlflow.search_runs(experiment_names=["graspexp"], output_format="list")
    artifacts = {a.path for a in mlflow.MlflowClient().list_artifacts(row.info.run_id)}
    assert {"approach_map_train.png", "approach_map_eval.png", "feature_importance.csv",
            "feature_importance_eval.png"} <= artifacts
    assert row.data.params["features.type"] == "grasp"
    model = load_model(tmp_path / "run" / "model.skops")
    assert set(input_columns(model[0])) <= set(MODEL_INPUT_COLUMNS) and "qw" in input_columns(model[0])


@pytest.mark.parametrize("override, words", [
    ("features.type=euler", ["features.type", "euler", "grasp", "pose", "rotation"]),
    ("train.scheme=loo", ["train.scheme", "loo", "repeated_kfold", "splits"]),
    ("train.scoring=auc", ["train.scoring", "auc", "neg_log_loss"]),
    ("train.decision_threshold=0.3", ["train.decision_threshold", "0.3", "default", "tuned"]),
    ("train.outer_folds=1", ["train.outer_folds", ">= 2"]),
    ("evaluate.top_k=0", ["evaluate.top_k", ">= 1"]),
    ("evaluate.top_fraction=1.5", ["evaluate.top_fraction", "<= 1"]),
    ("+evaluate.top_n=5", ["evaluate.top_n", "top_k"]),
])
def test_bad_learning_settings_fail_before_anything_runs(override: str, words: list[str], small_cfg,
                                                          tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as raised:
        run(small_cfg(override), tmp_path / "run")
    assert all(word in str(raised.value) for word in words), str(raised.value)
    assert not (tmp_path / "run" / "chunks").exists()


def test_svm_probability_is_set_by_graspexp() -> None:
    cfg = compose_config(["classifier=svm", "+classifier.params.probability=false"])
    with pytest.raises(ConfigError, match="classifier.params.probability=False .* graspexp sets it"):
        CLASSIFIERS.build(cfg.classifier, features=POSE_COLUMNS, seed=0)


def test_a_dataset_without_the_quaternion_is_named_for_the_feature_sets_that_read_it(grasps, tmp_path: Path) -> None:
    path = tmp_path / "old.parquet"
    grasps[0].drop(columns=QUATERNION_COLUMNS).to_parquet(path)
    train = [*SMALL, "stage=train", f"train.dataset={path}", "tracking.enabled=false"]
    with pytest.raises(ConfigError, match=r"features=rotation reads; missing \['qx', 'qy', 'qz', 'qw'\]"):
        run(compose_config([*train, "features=rotation"]), tmp_path / "rotation")
    assert "train/roc_auc_mean" in run(compose_config([*train, "features=pose"]), tmp_path / "pose")


def test_non_finite_features_of_usable_rows_are_named_before_anything_trains(grasps, tmp_path: Path) -> None:
    """A random forest takes a NaN without a word: a dataset given to training must hold numbers."""
    dataset = grasps[0].copy()
    dataset.loc[[3, 7], "rel_x"] = np.nan
    dataset.loc[5, "qw"] = np.inf
    path = tmp_path / "edited.csv"
    dataset.to_csv(path, index=False)
    cfg = compose_config([*SMALL, "stage=train", f"train.dataset={path}", "tracking.enabled=false"])
    with pytest.raises(ConfigError) as error:
        validate(cfg, tmp_path / "given", ["train"])
    ids = dataset["grasp_id"].tolist()
    line = str(error.value).splitlines()[0]
    assert line.startswith(f"train.dataset='{path} (")
    assert f"rel_x in the rows of grasp_id {ids[3]}, {ids[7]}" in line and f"qw in the row of grasp_id {ids[5]}" in line

    # The run's own dataset, read by the train stage, is checked the same way.
    own = tmp_path / "own"
    own.mkdir()
    dataset.to_parquet(own / "dataset.parquet")
    with pytest.raises(ConfigError, match=f"rel_x in the rows of grasp_id {ids[3]}, {ids[7]}"):
        run(compose_config([*SMALL, "stage=train", "tracking.enabled=false"]), own)
    assert not (own / "model.skops").exists()


def test_rows_left_out_of_training_may_hold_nan(grasps, tmp_path: Path) -> None:
    """An unstable trial may have NaN poses and a failed one measured nothing: neither is trained on."""
    dataset = grasps[0].copy()
    dataset.loc[[3, 7], "rel_x"] = np.nan
    dataset.loc[[3, 7], "outcome"] = "unstable"
    failed = pd.DataFrame([{"grasp_id": 1000, "gripper": "two", "object": "cube", "success": False,
                            "outcome": "failed"}])
    path = tmp_path / "kept.parquet"
    pd.concat([dataset, failed], ignore_index=True).to_parquet(path)
    metrics = run(compose_config([*SMALL, "stage=train", f"train.dataset={path}", "tracking.enabled=false"]),
                  tmp_path / "run")
    assert metrics["train/rows"] == len(dataset) - 2


def test_non_finite_features_in_the_fresh_grasps_evaluate_reuses_are_named_before_scoring(tmp_path: Path) -> None:
    """Evaluation reuses finished chunks of fresh grasps (this run directory's, or collect.resume's): one
    edited or corrupted to hold a NaN must not be scored without a word."""
    base = [*SMALL, "tracking.enabled=false"]
    run(compose_config([*base, "stage=all"]), tmp_path / "run")
    (chunk, *_) = sorted((tmp_path / "run" / "chunks" / "evaluate").glob("chunk_*.parquet"))
    rows = pd.read_parquet(chunk)
    usable = rows.index[~rows["outcome"].isin(["unstable", "failed"])][0]
    rows.loc[usable, "rel_y"] = np.nan
    rows.to_parquet(chunk)
    (tmp_path / "run" / "evaluation.parquet").unlink()
    evaluate = [*base, "stage=evaluate"]
    with pytest.raises(ConfigError) as error:
        run(compose_config(evaluate), tmp_path / "run")
    assert str(error.value).splitlines()[0].startswith(
        f"hydra.run.dir='{tmp_path / 'run' / 'chunks' / 'evaluate'} (not a finite number: rel_y in the row of "
        f"grasp_id {rows.loc[usable, 'grasp_id']})")
    assert not (tmp_path / "run" / "evaluation.parquet").exists()

    # Taken into another run by collect.resume, the chunk is named under that key.
    model = tmp_path / "run" / "model.skops"
    with pytest.raises(ConfigError, match=r"^collect.resume='.*evaluate \(not a finite number: rel_y"):
        run(compose_config([*evaluate, f"collect.resume={tmp_path / 'run'}", f"evaluate.model={model}"]),
            tmp_path / "other")

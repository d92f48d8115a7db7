"""The surface samplers (antipodal, surface_normal) and coverage: contacts on the collision hulls, pairs that fit
the hand, candidates that depend on the grasp id alone, collections that run with either, and coverage's
definition."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from conftest import compose_config
from graspexp.core.geometry import rotation_matrices
from graspexp.learn.coverage import coverage
from graspexp.sim.meshes import ConvexHulls
from graspexp.sim.pose import Pose
from graspexp.sim.registries import GRIPPERS, OBJECTS
from graspexp.sim.samplers import AntipodalSampler, RestingSurface, build_sampler
from graspexp.stages import run
from graspexp.stages.collect import reference_grasps
from graspexp.stages.settings import Settings
from graspexp.tracking.report import Row, render_markdown


def sampler_for(gripper: str, obj: str, sampler: str, *overrides: str) -> tuple[object, RestingSurface, object]:
    """The sampler a job of this gripper, object and sampler builds, on the object's surface in its own frame."""
    settings = Settings.from_config(compose_config([f"gripper={gripper}", f"object={obj}", f"sampler={sampler}",
                                                    *overrides]))
    hand, thing = GRIPPERS.build(settings.gripper, cache_dir=settings.paths.assets), OBJECTS.build(settings.object, cache_dir=settings.paths.assets)
    surface = RestingSurface.of(thing, sampler)
    return build_sampler(settings.sampler, hand.geometry, lambda: surface, lambda: None), surface, hand.geometry


def hull_normals(hulls: ConvexHulls, points: np.ndarray) -> np.ndarray:
    """Per point on the hulls' boundary (n, 3): the outward normal of a hull face it lies on."""
    distances = np.einsum("hpk,nk->nhp", hulls.planes[:, :, :3], points) - hulls.planes[None, :, :, 3]
    on_hull = np.abs(distances.max(axis=2)) < 1e-9  # (n, h): on that hull's boundary
    score = np.where(on_hull[:, :, None], np.abs(distances), np.inf).reshape(len(points), -1)
    return hulls.planes[:, :, :3].reshape(-1, 3)[np.argmin(score, axis=1)]


@pytest.mark.parametrize("gripper, obj", [("two", "duck"), ("panda", "mug"), ("panda", "bunny")])
def test_antipodal_contacts_lie_on_the_collision_surface_level_and_fit_the_hand(gripper: str, obj: str) -> None:
    """Both contacts are on the outer surface of the hulls (on one's boundary, inside none), the axis within
    axis_tilt_max_deg (30) of horizontal: the surface the fingers meet, not the visual mesh."""
    sampler, surface, hand = sampler_for(gripper, obj, "antipodal")
    pairs = [sampler.pairs(np.random.default_rng([7, k])) for k in range(40)]
    first, second, axes = (np.concatenate([p[i][p[3]] for p in pairs]) for i in range(3))
    assert len(first) >= 10
    for contacts in (first, second):
        distances = np.einsum("hpk,nk->nhp", surface.hulls.planes[:, :, :3], contacts) - \
            surface.hulls.planes[None, :, :, 3]
        assert np.abs(distances.max(axis=2)).min(axis=1).max() < 1e-9 and distances.max(axis=2).min() > -1e-9
    widths = np.linalg.norm(second - first, axis=1)
    assert (widths > 0).all() and widths.max() <= hand.max_opening
    assert np.abs(axes[:, 2]).max() <= math.sin(math.radians(30.0)) + 1e-12
    rejected = np.concatenate([p[3] for p in pairs])
    assert not rejected.all(), "a cone and an opening that reject nothing test nothing"


def test_a_narrower_cone_keeps_pairs_closer_to_antipodal() -> None:
    """Each kept pair's axis lies inside the cone about both inward normals of the hulls: half-angle atan(mu)."""
    for mu in (0.4, 1.0):
        sampler, surface, _ = sampler_for("two", "duck", "antipodal", f"sampler.friction_coefficient={mu}")
        draws = [sampler.pairs(np.random.default_rng([3, k])) for k in range(40)]
        first, second, axes, kept = (np.concatenate(part) for part in zip(*draws))
        assert kept.sum() >= 3
        inward = np.einsum("ij,ij->i", -hull_normals(surface.hulls, first[kept]), axes[kept])
        outward = np.einsum("ij,ij->i", hull_normals(surface.hulls, second[kept]), axes[kept])
        assert min(inward.min(), outward.min()) >= math.cos(math.atan(mu)) - 1e-9


def test_the_tilt_bound_keeps_steep_pairs_out() -> None:
    """On a cube 10 cm above the ground, whose top and bottom faces make vertical pairs."""
    rises = []
    for tilt in (10, 90):
        settings = Settings.from_config(compose_config(["object=cube", "sampler=antipodal",
                                                        f"sampler.axis_tilt_max_deg={tilt}"]))
        raised = RestingSurface.of(OBJECTS.build(settings.object, cache_dir=settings.paths.assets), "antipodal", Pose((0.0, 0.0, 0.1)))
        sampler = build_sampler(settings.sampler, GRIPPERS.build(settings.gripper, cache_dir=settings.paths.assets).geometry,
                                lambda raised=raised: raised, lambda: None)
        draws = [sampler.pairs(np.random.default_rng([5, k])) for k in range(30)]
        rises.append(np.concatenate([np.abs(axes[kept, 2]) for _, _, axes, kept in draws]))
    assert rises[0].max() <= math.sin(math.radians(10.0)) + 1e-12 and rises[1].max() > 0.9


def test_the_antipodal_hand_closes_along_the_contact_axis_at_their_midpoint() -> None:
    sampler, surface, hand = sampler_for("two", "duck", "antipodal")
    checked = 0
    for k in range(40):
        first, second, axes, kept = sampler.pairs(np.random.default_rng([k]))
        if not kept.any():  # the candidate comes from a later draw
            continue
        checked += 1
        candidate = sampler.sample(np.random.default_rng([k]))
        aim = np.asarray(surface.centre) + np.asarray(candidate.offset)
        midpoints = (first + second) / 2.0
        match = np.flatnonzero(kept & (np.linalg.norm(midpoints - aim, axis=1) < 1e-12))
        assert len(match) == 1, "the candidate aims at a kept pair's midpoint of its first draw"
        turn = rotation_matrices(np.array([candidate.orientation]))[0]
        assert np.allclose(turn @ np.asarray(hand.closing_axis), axes[match[0]], atol=1e-9)
        assert np.allclose(turn[:, 2], candidate.direction, atol=1e-9) and candidate.direction[2] <= 0.0
        assert candidate.depth == 0.0
    assert checked >= 5


def test_surface_normal_approaches_along_the_inward_normal_from_above() -> None:
    sampler, surface, _ = sampler_for("three", "mug", "surface_normal")
    for k in range(20):
        candidate = sampler.sample(np.random.default_rng([k]))
        point = np.asarray(surface.centre) + np.asarray(candidate.offset)
        _, distance, face = trimesh.proximity.closest_point(surface.mesh, point[None])
        assert distance[0] < 1e-3
        assert np.allclose(candidate.direction, -surface.mesh.face_normals[face[0]], atol=1e-9)
        assert candidate.direction[2] <= 1e-12 and 0.0 <= candidate.depth <= 0.03


def test_the_same_id_gives_the_same_candidate() -> None:
    sampler, _, _ = sampler_for("panda", "duck", "antipodal")
    again, _, _ = sampler_for("panda", "duck", "antipodal")
    assert sampler.sample(np.random.default_rng([0, 0, 5])) == again.sample(np.random.default_rng([0, 0, 5]))
    assert sampler.sample(np.random.default_rng([0, 0, 5])) != sampler.sample(np.random.default_rng([0, 0, 6]))


def test_a_hand_without_a_closing_axis_takes_a_roll() -> None:
    sampler, _, hand = sampler_for("three", "duck", "antipodal")
    assert hand.closing_axis is None and isinstance(sampler, AntipodalSampler)
    rolls = {sampler.sample(np.random.default_rng([k])).orientation for k in range(5)}
    assert len(rolls) == 5


def dataset(run_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(run_dir / "dataset.parquet")


@pytest.mark.slow
@pytest.mark.parametrize("sampler", ["antipodal", "surface_normal"])
def test_a_collection_is_the_same_for_one_worker_or_two(sampler: str, small_cfg, tmp_path: Path) -> None:
    grasps = ["stage=collect", "tracking.enabled=false", f"sampler={sampler}", "collect.num_grasps=12",
              "object=duck"]
    run(small_cfg(*grasps, "executor.workers=2"), tmp_path / "two")
    run(small_cfg(*grasps, "executor.workers=1"), tmp_path / "one")
    rows = dataset(tmp_path / "one")
    pd.testing.assert_frame_equal(dataset(tmp_path / "two"), rows, check_exact=True)
    assert len(rows) == 12 and rows["outcome"].ne("unstable").sum() >= 10


def test_coverage_is_logged_against_a_reference_folder(small_cfg, tmp_path: Path) -> None:
    run(small_cfg("stage=collect", "tracking.enabled=false", "sampler=antipodal", "collect.num_grasps=10"),
        tmp_path / "runs" / "antipodal")
    run(small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=10",
                  f"collect.coverage_reference={tmp_path / 'runs'}"), tmp_path / "hemisphere")
    metrics = json.loads((tmp_path / "hemisphere" / "metrics.json").read_text())
    reference = reference_grasps(str(tmp_path / "runs"), "two", "cube")
    assert len(reference) == 10 and reference["success"].any()
    assert metrics["collect/coverage"] == coverage(dataset(tmp_path / "hemisphere"), reference)


def grasps(*rows: tuple[float, float, float, float, bool]) -> pd.DataFrame:
    """Grasps at (x, y, z) m turned by an angle (deg) about z, with their labels."""
    frame = pd.DataFrame(rows, columns=["rel_x", "rel_y", "rel_z", "angle", "success"])
    half = np.radians(frame.pop("angle")) / 2.0
    return frame.assign(qx=0.0, qy=0.0, qz=np.sin(half), qw=np.cos(half))


def test_coverage_counts_a_millimetre_as_a_degree() -> None:
    sampled = grasps((0.0, 0.0, 0.0, 0.0, True), (0.5, 0.0, 0.0, 0.0, False))
    reference = grasps((0.010, 0.0, 0.0, 0.0, True),   # 10 mm: covered
                       (0.010, 0.0, 0.0, 6.0, True),   # 10 mm + 6 degrees = 16: not
                       (0.0, 0.0, 0.0, 350.0, True),   # 10 degrees the short way round: covered
                       (0.5, 0.0, 0.0, 0.0, True))     # next to a failure only: not
    assert coverage(sampled, reference) == 0.5
    assert coverage(sampled, reference, epsilon=16.5) == 0.75
    assert coverage(sampled.assign(success=False), reference) == 0.0
    assert math.isnan(coverage(sampled, reference.assign(success=False)))


def test_active_sampling_robustness_and_the_audit_run_with_a_surface_sampler(small_cfg, tmp_path: Path) -> None:
    collect = ["stage=collect", "tracking.enabled=false", "sampler=antipodal", "collect.sampling=active",
               "collect.num_grasps=14", "active.initial=10", "active.batch=2", "active.candidates=3",
               "collect.perturbations=1"]
    run(small_cfg(*collect), tmp_path / "data")
    rows = dataset(tmp_path / "data")
    assert len(rows) == 14 and rows["active_round"].max() == 2 and rows["robustness"].notna().any()
    metrics = run(small_cfg("stage=audit", "tracking.enabled=false", "sampler=antipodal", "audit.grasps=3",
                            "audit.perturbations=1", f"audit.dataset={tmp_path / 'data' / 'dataset.parquet'}"),
                  tmp_path / "audit")
    assert metrics["audit/grasps"] == 3 and metrics["audit/agreement"] == 1.0


def test_the_report_shows_coverage_when_a_run_measured_it() -> None:
    measured = Row("two", "duck", "sampler=antipodal", {"eval/accuracy": 0.8, "collect/grasps": 250.0,
                                                          "collect/success_rate": 0.8, "collect/coverage": 0.625})
    plain = Row("two", "duck", "sampler=hemisphere", {"eval/accuracy": 0.9, "collect/success_rate": 0.9})
    text = render_markdown("report", [measured, plain], [], "report.png")
    assert "| two | duck | sampler=antipodal | 250 | 0.800 | 0.625 |" in text
    assert "| two | duck | sampler=hemisphere | n/a | 0.900 | n/a |" in text
    assert "Coverage" not in render_markdown("report", [plain], [], "report.png")

"""The collision surface: points on the outer boundary of the convex hulls PyBullet collides, with outward normals,
in the frame of the object's surface mesh, the same for the same seed; rays that leave the union of the hulls."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import trimesh

from graspexp import scene
from graspexp.core.errors import ConfigError
from graspexp.sim.engine import connect
from graspexp.sim.meshes import BRIDGE, ConvexHulls
from graspexp.sim.objects.library import RandomSet
from graspexp.sim.objects.object_type import ObjectType
from graspexp.sim.pose import Pose
from graspexp.sim.registries import OBJECTS

# Each with PyBullet's collision margin about its shape: 1 mm about a mesh's hulls, none about a box.
OBJECTS_TO_TEST = [(["object=cube"], 0.0), (["object=duck"], 0.001), (["object=mug"], 0.001),
                   (["object=bunny"], 0.001), (["object=teddy"], 0.001), (["object=lego"], 0.0),
                   (["object=random", "object.index=123"], 0.001)]  # 123: an OBJ of 123 groups


def built(*overrides: str) -> ObjectType:
    return scene(list(overrides)).object


def plane_distances(hulls: ConvexHulls, points: np.ndarray) -> np.ndarray:
    """Per point and hull (n, h): the largest signed distance to the hull's planes (<= 0 inside)."""
    distances = np.einsum("hpk,nk->nhp", hulls.planes[:, :, :3], points) - hulls.planes[None, :, :, 3]
    return distances.max(axis=2)


def check_surface(obj: ObjectType, count: int = 400) -> tuple[np.ndarray, np.ndarray]:
    points, normals = obj.surface_points(count, seed=3)
    hulls = obj.collision_hulls()
    assert points.shape == normals.shape == (count, 3) and points.dtype == normals.dtype == np.float64
    distances = plane_distances(hulls, points)
    assert np.abs(distances).min(axis=1).max() < 1e-9, "every point lies on a hull's boundary"
    assert distances.min() > -1e-9, "and inside no other hull"
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert hulls.inside(points - 1e-5 * normals).all() and not hulls.inside(points + BRIDGE * normals).any(), \
        "normals point out of the solid"
    again, _ = obj.surface_points(count, seed=3)
    other, _ = obj.surface_points(count, seed=4)
    assert np.array_equal(points, again) and not np.array_equal(points, other)
    return points, normals


@pytest.mark.parametrize("overrides, margin", OBJECTS_TO_TEST, ids=[o[0][-1] for o in OBJECTS_TO_TEST])
def test_surface_points_lie_on_the_hulls_pybullet_collides(overrides: list[str], margin: float) -> None:
    """A 0.5 mm ball 3 mm out along a point's normal is 3 - 0.5 mm from the body's collision shape, less its margin
    (unless another part of the body is nearer): the points are on the shape of the body PyBullet loads, in its
    frame."""
    obj = built(*overrides)
    points, normals = check_surface(obj)
    client = connect()
    try:
        body = obj.create_body(client, Pose((0.0, 0.0, 0.0)))
        ball = client.createMultiBody(0, client.createCollisionShape(pb.GEOM_SPHERE, radius=0.0005))
        gaps = []
        for point, normal in zip(points[:40], normals[:40]):
            client.resetBasePositionAndOrientation(ball, (point + 0.003 * normal).tolist(), (0.0, 0.0, 0.0, 1.0))
            gaps.append(min(contact[8] for contact in client.getClosestPoints(body, ball, 0.05)))
    finally:
        client.disconnect()
    assert abs(np.median(gaps) - (0.0025 - margin)) < 1e-4


def test_points_are_uniform_by_area_and_scale_with_the_object() -> None:
    cube = built("object=cube")
    points, normals = cube.surface_points(6000, seed=0)
    shares = np.unique(np.round(normals, 6), axis=0, return_counts=True)[1] / 6000
    assert len(shares) == 6 and np.abs(shares - 1 / 6).max() < 0.02
    assert np.allclose(np.abs(points).max(axis=0), 0.025)
    large, _ = built("object=cube", "object.scale=2").surface_points(10, seed=0)
    assert np.allclose(np.abs(large).max(), 0.05, atol=0.01) and np.abs(large).max() <= 0.05 + 1e-12


def test_a_mesh_object_s_points_lie_on_its_decomposition(tmp_path) -> None:
    mesh = trimesh.creation.capsule(height=0.04, radius=0.015)
    mesh.export(tmp_path / "capsule.stl")
    obj = built("object=mesh", f"object.mesh={tmp_path / 'capsule.stl'}", "object.decomposition=hull",
                f"paths.assets={tmp_path}")
    points, _ = check_surface(obj, 200)
    assert np.abs(trimesh.proximity.signed_distance(mesh.convex_hull, points)).max() < 1e-6


def test_a_set_member_has_its_own_surface() -> None:
    first, second = (OBJECTS.build(member) for member in RandomSet(name="test_pair", split="test", limit=2).entries)
    a, b = check_surface(first, 100)[0], check_surface(second, 100)[0]
    assert not np.allclose(a, b)


def test_a_ray_leaves_the_union_of_the_hulls_not_the_hull_it_starts_in() -> None:
    """Two 2 cm cubes side by side along x, overlapping by 5 mm, and a third 1 mm beyond (within BRIDGE): a ray from
    the first's outer face along +x leaves at the third's far face, with its normal."""
    corners = trimesh.creation.box(extents=(0.02, 0.02, 0.02)).vertices
    hulls = ConvexHulls.of([corners, corners + [0.015, 0.0, 0.0], corners + [0.036, 0.0, 0.0]])
    distance, normal = hulls.exits(np.array([[-0.01, 0.0, 0.0], [-0.01, 0.0, 0.0]]),
                                   np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]))
    assert np.isclose(distance[0], 0.056) and np.allclose(normal[0], [1.0, 0.0, 0.0])
    assert distance[1] == 0.0 and not normal[1].any(), "a ray out of the solid enters nothing"
    points, normals, outer = hulls.draw(np.random.default_rng(0), 2000)
    across = np.abs(normals[:, 0]) > 0.5
    assert set(np.round(points[outer & across, 0], 9)) == {-0.01, 0.046}, \
        "the faces inside the overlap and across the narrow gap are not surface"


def test_an_object_without_collision_geometry_is_a_one_line_error(tmp_path) -> None:
    urdf = tmp_path / "ghost.urdf"
    urdf.write_text('<robot name="ghost"><link name="base"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" '
                    'ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial><visual><geometry><box size="0.05 0.05 0.05"/>'
                    '</geometry></visual></link></robot>')
    with pytest.raises(ConfigError) as error:
        built("object=cube", f"object.urdf={urdf}").surface_points(10, seed=0)
    assert error.value.key == "object.urdf" and error.value.value == str(urdf) and "collision" in error.value.allowed

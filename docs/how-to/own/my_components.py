"""A researcher's own gripper type, object type and stage, kept outside graspexp's package and its conf/:

    python run.py plugins=[docs/how-to/own/my_components.py] hydra.searchpath=[file://$PWD/docs/how-to/own/conf] \
        gripper=wide_jaw object=cylinder stage=collect
    python run.py plugins=[docs/how-to/own/my_components.py] stage=summary \
        summary.dataset=outputs/runs/<run>/dataset.parquet

`plugins` imports this file before anything is read, so the types and the stage it registers are found as
graspexp's own are; the folder on Hydra's search path holds their options (conf/gripper/wide_jaw.yaml,
conf/object/cylinder.yaml). tests/test_plugins.py runs these.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import trimesh

from graspexp.core.files import atomic_write
from graspexp.core.settings import Spec
from graspexp.dataset import dataset_scene, load_dataset, usable_rows
from graspexp.sim.engine import pb  # PyBullet, loaded without its console banner
from graspexp.sim.grippers.parallel_jaw import ParallelJaw, ParallelJawParameters
from graspexp.sim.meshes import ConvexHulls
from graspexp.sim.objects.object_type import ObjectParameters, ObjectType, RestRpy
from graspexp.sim.pose import Pose
from graspexp.sim.registries import GRIPPERS, OBJECTS
from graspexp.stages.job import Job
from graspexp.stages.stage import STAGES, Input, Source, Stage

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient


# -- a gripper type: a parallel jaw that opens wider, with longer fingers -------------------------------------
@dataclass(frozen=True, kw_only=True)
class WideJawParameters(ParallelJawParameters):
    max_opening: Annotated[float, Spec("distance between the pads fully open", "m", gt=0)] = 0.12
    finger_length: Annotated[float, Spec("finger length along the approach", "m", gt=0)] = 0.07


@GRIPPERS.register("wide_jaw")
class WideJaw(ParallelJaw):
    """A parallel jaw generated from its dimensions, 12 cm open, with 7 cm fingers."""

    Parameters = WideJawParameters


# -- an object type made in PyBullet itself, with no file ------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class CylinderParameters(ObjectParameters):
    radius: Annotated[float, Spec("radius", "m", gt=0)] = 0.025
    height: Annotated[float, Spec("height", "m", gt=0)] = 0.08
    rest_rpy: RestRpy = (0.0, 0.0, 0.0)  # standing on its base


@OBJECTS.register("cylinder")
class Cylinder(ObjectType):
    """A solid cylinder, made with no file."""

    Parameters = CylinderParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = CylinderParameters(**parameters)
        super().__init__(name=name, parameters=p)
        self.radius, self.height = p.radius * self.scale, p.height * self.scale
        self.source = f"a cylinder, {self.radius:g} m by {self.height:g} m"
        self._mesh = trimesh.creation.cylinder(radius=self.radius, height=self.height, sections=48)

    def create_body(self, client: BulletClient, frame: Pose) -> int:
        shape = client.createCollisionShape(pb.GEOM_CYLINDER, radius=self.radius, height=self.height)
        looks = client.createVisualShape(pb.GEOM_CYLINDER, radius=self.radius, length=self.height)
        body = client.createMultiBody(self.mass, shape, looks, frame.position, frame.orientation)
        client.changeDynamics(body, -1, **self.dynamics)
        return body

    def surface_mesh(self) -> trimesh.Trimesh:
        return self._mesh.copy()

    def collision_hulls(self) -> ConvexHulls:
        return ConvexHulls.of([np.asarray(self._mesh.vertices)])


# -- a stage: the success rate of a dataset's grasps by approach angle ----------------------------------------
@dataclass(frozen=True)
class SummarySettings:
    """stage=summary: the success rate per band of approach angles."""

    dataset: Annotated[str | None, Spec("a dataset.parquet; null: this run's own",
                                        allowed="a dataset file path, or null")] = None
    band_deg: Annotated[float, Spec("width of a band of approach angles", "deg", gt=0, le=90)] = 15.0


def summary(job: Job) -> None:
    s = job.settings.summary
    rows = usable_rows(job.dataset_from(s.dataset, KEY))
    bands = (rows["approach_polar"] // s.band_deg * s.band_deg).rename("approach_from_deg")
    table = rows.groupby(bands)["success"].agg(["count", "mean"]).reset_index()
    path = atomic_write(job.run_dir / "summary.csv", lambda tmp: table.to_csv(tmp, index=False))
    job.log_metrics("summary", {"bands": float(len(table))})
    job.log_artifacts(path)


KEY = "summary.dataset"
DATASET = Input(KEY, "dataset.parquet", partial(load_dataset, key=KEY), "a dataset")
STAGES.register("summary")(Stage(
    "summary", "the success rate of a dataset's grasps by approach angle", summary,
    sections={"summary": SummarySettings}, reads=(DATASET,), writes=("summary.csv",),
    source=Source(DATASET, partial(dataset_scene, key=KEY))))

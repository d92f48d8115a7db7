"""Pictures of a job's grasps: which of its scored grasps are pictured, rendered by graspexp.sim.render and drawn
by graspexp.sim.pictures; and the checks that a dataset is of the job's scene and that a replay ended as stored.

They are made in the job's own process after the grasps were collected, never inside collection workers.
A grasp pictured in action is executed again, and must end as its stored row says (the trial is
deterministic): another ending is a ReplayMismatch, raised once its pictures are written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from graspexp.core.errors import ReplayMismatch
from graspexp.core.figures import plt
from graspexp.core.geometry import quaternion_from_euler, rotation_matrices
from graspexp.dataset import POSE_COLUMNS, POSITION_COLUMNS, QUATERNION_COLUMNS
from graspexp.sim.camera import DepthCamera, Observation
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.sim.pictures import Picture, save_grasp_views, save_picture_grid
from graspexp.sim.render import RenderSettings, mark_grasps, replay_grasp
from graspexp.sim.simulator import Simulator

if TYPE_CHECKING:
    from graspexp.stages.scene import Scene



def scene_names(dataset: pd.DataFrame) -> set[tuple[str, str]]:
    """The (gripper, object) names a dataset's rows were collected with."""
    return {(str(g), str(o)) for g, o in dataset[["gripper", "object"]].drop_duplicates().itertuples(index=False)}


def of_scene(dataset: pd.DataFrame, names: Mapping[str, str]) -> bool:
    """The rows were collected with the gripper and object `names` names (a scene's built components' names, as
    every row records them); a dataset without the names is taken as is."""
    if not {"gripper", "object"} <= set(dataset.columns):
        return True
    return scene_names(dataset) == {(names["gripper"], names["object"])}


def check_replayed(stored: Mapping[str, Any], again: Mapping[str, Any], where: str) -> None:
    """ReplayMismatch unless the grasp executed `again` ended as its `stored` row says it did."""
    if again["outcome"] != stored["outcome"]:
        raise ReplayMismatch(f"grasp {again['grasp_id']} of {where} ended {again['outcome']} when "
                             f"executed again, but its row says {stored['outcome']}: the trial did not reproduce "
                             "(collected with other code or another pybullet?)")


def save_grasp_views_of(simulator: Simulator, scored: pd.DataFrame, render: RenderSettings, title: str,
                        path: Path) -> Path:
    """Where the scored grasps are around the object, coloured by label and by predicted probability (a grasp
    scored more than once, in several repeats of the held-out folds, with its mean probability)."""
    grasps = scored.groupby("grasp_id", sort=True).agg(
        {**{column: "first" for column in [*POSE_COLUMNS, *QUATERNION_COLUMNS, "label"] if column in scored},
         "predicted_probability": "mean"})
    if set(QUATERNION_COLUMNS) <= set(grasps.columns):
        orientations = grasps[QUATERNION_COLUMNS].to_numpy()
    else:  # a dataset from before the quaternion columns: its angles say the same
        orientations = np.array([quaternion_from_euler(tuple(rpy)) for rpy in grasps[POSE_COLUMNS[3:]].to_numpy()])
    marks = mark_grasps(simulator, grasps[POSITION_COLUMNS].to_numpy(), orientations, render.width, render.height)
    return save_grasp_views(marks, grasps["label"].to_numpy(), grasps["predicted_probability"].to_numpy(), title,
                            path)


def save_grasp_snapshots(simulator: Simulator, scored: pd.DataFrame, stream: int, render: RenderSettings,
                         title: str, path: Path) -> Path:
    """grasps_eval.png: the k grasps planning ranks most likely to succeed and the k most confidently wrong,
    each executed again and pictured when the fingers have closed and when the trial ends."""
    k = render.grasps
    best = scored.sort_values(["expected_probability", "grasp_id"], ascending=[False, True]).head(k)
    mistaken = scored[scored["predicted"] != scored["label"]]
    mistaken = mistaken.assign(error=(mistaken["label"].astype(float) - mistaken["predicted_probability"]).abs())
    wrong = mistaken.sort_values(["error", "grasp_id"], ascending=[False, True]).head(k)
    replayed = {int(i): replay_grasp(simulator, stream, int(i), render.width, render.height)
                for i in pd.concat([best, wrong])["grasp_id"].unique()}

    def pictures(rows: pd.DataFrame, probability: str) -> tuple[list[Picture], list[Picture]]:
        closed, ended = [], []
        for row in rows.itertuples(index=False):
            shot = replayed[int(row.grasp_id)]
            caption = f"grasp {row.grasp_id}: {row.outcome}, predicted {getattr(row, probability):.2f}"
            closed.append(Picture(shot.frames[0].rgb if len(shot.frames) > 1 else None, caption))
            ended.append(Picture(shot.frames[-1].rgb, shot.captions[-1]))
        return closed, ended

    best_closed, best_ended = pictures(best, "expected_probability")
    wrong_closed, wrong_ended = pictures(wrong, "predicted_probability")
    rows = [(f"the {k} ranked most likely to succeed (the predicted success of their expected pose): fingers closed",
             best_closed),
            ("... when the trial ended", best_ended)]
    if len(wrong):
        rows += [(f"the {len(wrong)} most confidently wrong (the predicted success of their recorded pose): fingers "
                  "closed", wrong_closed),
                 ("... when the trial ended", wrong_ended)]
    written = save_picture_grid(rows, f"{title}: {len(mistaken)} of {len(scored)} predicted wrong",
                                path)
    for row in pd.concat([best, wrong]).itertuples(index=False):
        check_replayed(row._asdict(), replayed[int(row.grasp_id)].row, "the fresh grasps")
    return written


def save_first_ranked(members: Sequence[Scene], scored: pd.DataFrame, stream: int, render: RenderSettings,
                      title: str, path: Path, count: int = 8) -> Path:
    """grasps_eval.png of an object set: on each of the first `count` objects (by name), the grasp the model ranks
    first among its candidates, executed again and pictured when the fingers have closed and when the trial ends;
    with a camera, first what it saw: the depth image and the cloud with that grasp drawn into it."""
    first = scored.sort_values(["expected_probability", "grasp_id"], ascending=[False, True]) \
        .groupby("object", sort=True).head(1).sort_values("object").head(count)
    scenes = {member.object.name: member for member in members}
    closed, ended, depths, clouds = [], [], [], []
    camera = members[0].camera if members else None
    for row in first.itertuples(index=False):
        if camera is not None:
            depth, cloud = seen(camera, scenes[str(row.object)], row._asdict(), (render.height, render.width))
            depths.append(Picture(depth, f"{row.object}: depth"))
            clouds.append(Picture(cloud, f"predicted {row.expected_probability:.2f}"))
        with scenes[str(row.object)].simulator() as simulator:
            shot = replay_grasp(simulator, stream, int(row.grasp_id), render.width, render.height)
        check_replayed(row._asdict(), shot.row, f"the fresh grasps of {row.object}")
        closed.append(Picture(shot.frames[0].rgb if len(shot.frames) > 1 else None,
                              f"{row.object}: {row.outcome}, predicted {row.expected_probability:.2f}"))
        ended.append(Picture(shot.frames[-1].rgb, shot.captions[-1]))
    rows = [("each object's grasp ranked first (the predicted success of its expected pose): fingers closed", closed),
            ("... when the trial ended", ended)]
    if camera is not None:
        rows = [("what the camera saw: depth (near: light)", depths),
                ("its cloud from the camera, the first-ranked grasp drawn (fingers red, approach blue)", clouds), *rows]
    return save_picture_grid(rows, f"{title}: the first-ranked grasp on {len(first)} held-out objects", path)


CROP_MARGIN = 0.5  # of the object's size in the image, around it


def seen(camera: DepthCamera, member: Scene, row: Mapping[str, Any], size: tuple[int, int]) \
        -> tuple[np.ndarray, np.ndarray]:
    """The first view's depth image of a member's object and its cloud drawn from that view with the grasp of `row`
    (its TCP pose in the object frame) into it (`drawn_view`)."""
    rest = member.rest.pose
    turn = rotation_matrices(np.asarray([rest.orientation]))[0]
    tcp_axes = rotation_matrices(np.asarray([[row[c] for c in QUATERNION_COLUMNS]], float))[0]
    tcp = turn @ np.asarray([row[c] for c in POSITION_COLUMNS], float) + np.asarray(rest.position)
    hand = member.gripper.geometry
    closing = turn @ tcp_axes @ np.asarray(hand.closing_axis or (1.0, 0.0, 0.0))
    return drawn_view(camera, member.observation("pictures"), tcp, closing, turn @ tcp_axes[:, 2], hand, size)


def drawn_view(camera: DepthCamera, view: Observation, tcp: np.ndarray, closing: np.ndarray, approach: np.ndarray,
               hand: HandGeometry, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The first view's depth image of what the camera saw, and its cloud drawn from that view with a grasp into it
    (its TCP at `tcp`, closing along `closing`, approaching along `approach`, world): fingers along the closing axis,
    the approach behind the TCP; both cropped to what was seen and scaled to `size` (h, w)."""
    eye, target = view.eyes[0], view.target
    depth, mask = view.depth[0].astype(float), view.mask[0]
    half = hand.max_opening / 2.0
    fingers = np.linspace(tcp - half * closing, tcp + half * closing, 60)
    behind = np.linspace(tcp, tcp - 2.0 * hand.finger_depth * approach, 60)
    rows_, columns = np.nonzero(mask)
    if len(rows_) == 0:
        blank = np.full((*size, 3), 255, np.uint8)
        return blank, blank
    box = _crop(rows_, columns, mask.shape)
    near, far = depth[mask].min(), depth[mask].max()
    shade = np.where(mask, 1.0 - (depth - near) / max(far - near, 1e-6), 0.0)
    depth_image = (plt.get_cmap("viridis")(shade)[..., :3] * 255).astype(np.uint8)
    depth_image[~mask] = 255
    cloud_image = np.full((*mask.shape, 3), 255, np.uint8)
    points = camera.pixels(view.points, eye, target)
    heights = view.points[:, 2]
    colours = (plt.get_cmap("Greys")(0.35 + 0.6 * (heights - heights.min()) / max(np.ptp(heights), 1e-6))[:, :3]
               * 255).astype(np.uint8)
    _paint(cloud_image, points, colours, 1)
    _paint(cloud_image, camera.pixels(behind, eye, target), np.array([[40, 90, 220]], np.uint8), 1)
    _paint(cloud_image, camera.pixels(fingers, eye, target), np.array([[220, 40, 40]], np.uint8), 1)
    return _scaled(depth_image[box], size), _scaled(cloud_image[box], size)


def _crop(rows: np.ndarray, columns: np.ndarray, shape: tuple[int, ...]) -> tuple[slice, slice]:
    """A square around the pixels (rows, columns), with CROP_MARGIN of their extent on each side."""
    middle = np.array([rows.min() + rows.max(), columns.min() + columns.max()]) / 2.0
    half = max(np.ptp(rows), np.ptp(columns), 8) * (0.5 + CROP_MARGIN)
    low = np.maximum(middle - half, 0).astype(int)
    high = np.minimum(middle + half, np.asarray(shape[:2]) - 1).astype(int) + 1
    return slice(low[0], high[0]), slice(low[1], high[1])


def _paint(image: np.ndarray, pixels: np.ndarray, colours: np.ndarray, radius: int = 0) -> None:
    """Set the pixels (n, 2: column, row) inside `image` to `colours` ((n, 3) or one), `radius` px around each."""
    colours = np.broadcast_to(colours, (len(pixels), 3))
    for dr in range(-radius, radius + 1):
        for dc in range(-radius, radius + 1):
            column, row = pixels[:, 0].astype(int) + dc, pixels[:, 1].astype(int) + dr
            inside = (row >= 0) & (row < image.shape[0]) & (column >= 0) & (column < image.shape[1])
            image[row[inside], column[inside]] = colours[inside]


def _scaled(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """`image` scaled (nearest pixel) to fit `size` (h, w), keeping its shape."""
    factor = min(size[0] / image.shape[0], size[1] / image.shape[1])
    rows = np.minimum((np.arange(int(image.shape[0] * factor)) / factor).astype(int), image.shape[0] - 1)
    columns = np.minimum((np.arange(int(image.shape[1] * factor)) / factor).astype(int), image.shape[1] - 1)
    return image[rows][:, columns]

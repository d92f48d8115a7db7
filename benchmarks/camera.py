"""What the camera costs (issue 39): milliseconds per rendered 640 x 480 view and per cloud made of it, and the share
of a collection one view per object takes. Feeds docs/benchmarks.md, "Camera".

On --objects test objects of pybullet_data's random set: the view of each rendered (TinyRenderer, one process) and
turned into a cloud (noise, back-projection, crop, fusion, voxel thinning, normals), each timed apart, the least of
--repeat; the whole observation as the stages make it (its own client: load, render, cloud), and the candidates
of a sampler on it (`--sampler`, view_antipodal); then --grasps trials of the object (one process, the collection's
protocol) against one view of it, and the geometry features of those grasps read from the view, with and without
what the camera could not see (features.occlusion).

    python -m benchmarks.camera                          # as in the docs: camera=side with GIGA's noise
    python -m benchmarks.camera camera=circle            # six views
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.lab import Load, print_machine


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10)
    parser.add_argument("--grasps", type=int, default=20, help="trials per object, as the novel-object preset's")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sampler", default="view_antipodal", help="a sampler on the view, timed per candidate")
    parser.add_argument("overrides", nargs="*", default=["camera=side", "camera.noise=dex"])
    args = parser.parse_args()
    from graspexp.config import compose
    from graspexp.learn.features import TCP_COLUMNS
    from graspexp.learn.geometry import Surface, surface_step
    from graspexp.learn.registries import FEATURES
    from graspexp.sim.camera import observe_alone, view_rng
    from graspexp.sim.engine import connect
    from graspexp.sim.objects.object_type import ObjectInstance
    from graspexp.sim.registries import CAMERAS, SAMPLERS
    from graspexp.sim.simulator import COLLECT_STREAM
    from graspexp.stages.scene import Scene
    from graspexp.stages.settings import Settings

    print_machine()
    load = Load()
    scene = Scene(Settings.from_config(compose(["experiment=novel_objects", "gripper=panda", "object.split=test",
                                                f"object.limit={args.objects}", "sampler=antipodal",
                                                *args.overrides])))
    camera = CAMERAS.build(scene.settings.camera)
    views = camera.p.count
    renders, clouds, observed, trials, points, on_view, on_mesh = [], [], [], [], [], [], []
    described: dict[bool, list[float]] = {False: [], True: []}  # features.occlusion -> s a grasp
    for member in scene.members:
        client = connect()  # the object alone, as observe_alone renders it
        body = ObjectInstance.load(member.object, client, member.rest.pose).body
        eye, target = camera.eyes(member.rest.centre)[0], member.rest.centre
        renders.append(min(_timed(lambda: camera.render(client, eye, target)) for _ in range(args.repeat)))
        whole = min(_timed(lambda: camera.observe(client, target, [body], view_rng(0, "x")))
                    for _ in range(args.repeat))
        clouds.append(whole / views - renders[-1])
        client.disconnect()
        rng = view_rng(0, member.object.name)
        observed.append(min(_timed(lambda: observe_alone(camera, member.object, member.rest, rng))
                            for _ in range(args.repeat)))
        seen = observe_alone(camera, member.object, member.rest, rng)
        points.append(len(seen.points))
        view_sampler = SAMPLERS.build({"type": args.sampler}, view=seen, hand=member.gripper.geometry)
        on_view.append(_timed(lambda: _draws(view_sampler, args.grasps)) / args.grasps)
        on_mesh.append(_timed(lambda: _draws(member.sampler, args.grasps)) / args.grasps)
        with member.simulator() as simulator:
            rows = []
            trials.append(_timed(lambda: rows.extend(simulator.run(list(range(args.grasps)), COLLECT_STREAM))))
        poses = np.array([[row[c] for c in TCP_COLUMNS] for row in rows if "rel_x" in row], dtype=float)
        cloud = Surface.in_frame(seen.points, seen.normals, member.rest.pose.position, member.rest.pose.orientation,
                                 seen.eyes)
        for occlusion in described:
            step = surface_step(FEATURES.build({"type": "geometry", "source": "view", "occlusion": occlusion},
                                               hand=member.gripper.geometry))
            described[occlusion].append(min(_timed(lambda: step.describe(poses, cloud))
                                            for _ in range(args.repeat)) / max(len(poses), 1))
    render_ms, cloud_ms, observe_ms = (1000 * float(np.median(t)) for t in (renders, clouds, observed))
    trial_s = float(np.median(trials))
    print(f"{' '.join(args.overrides)}: {views} view(s) of {camera.p.width} x {camera.p.height}, {len(renders)} objects, "
          f"median {np.median(points):.0f} points a cloud")
    print(f"render: {render_ms:.1f} ms a view (TinyRenderer, depth and mask)")
    print(f"cloud: {cloud_ms:.1f} ms a view (noise, back-projection, crop, voxels, normals)")
    print(f"observe: {observe_ms:.1f} ms an object, all its views, in a client of its own (as stages do)")
    print(f"candidates: {1000 * float(np.median(on_view)):.1f} ms each on the view ({args.sampler}), "
          f"{1000 * float(np.median(on_mesh)):.1f} ms on the mesh ({scene.settings.sampler['type']})")
    print(f"trials: {trial_s:.2f} s for {args.grasps} grasps of an object; one observation is "
          f"{100 * observe_ms / 1000 / (trial_s + observe_ms / 1000):.1f} % of that object's collection")
    print(f"features: {1000 * float(np.median(described[False])):.2f} ms a grasp on the view, "
          f"{1000 * float(np.median(described[True])):.2f} ms with features.occlusion")
    print(f"others' share of the machine while it ran: {100 * load.others_share():.0f} %")


def _draws(sampler, count: int) -> None:
    """`count` candidates of `sampler`, each from its own stream as a collection draws them."""
    from graspexp.sim.samplers import NoCandidate

    for k in range(count):
        try:
            sampler.sample(np.random.default_rng([0, 0, k]))
        except NoCandidate:
            pass


def _timed(work) -> float:
    started = time.perf_counter()
    work()
    return time.perf_counter() - started


if __name__ == "__main__":
    main()

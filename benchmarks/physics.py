"""The physics a grasp trial needs, measured apart from the framework: a run instrumented from outside,
the replay of exactly its simulation calls, and the rate of a hand touching nothing: the physics-only figures of
benchmarks.collect and benchmarks.study (a module they import, not a script).

Standard library only at the top level: spawned processes import this module with the script.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from benchmarks.lab import Timed

if TYPE_CHECKING:
    from graspexp.sim.pose import Pose
    from graspexp.sim.simulator import SceneSpec, Simulator

CONTROL_CALLS = ("changeConstraint", "setJointMotorControl2")  # the only state-changing calls after a reset


@dataclass
class TrialLog:
    """One trial as the physics saw it: its start pose, every state-changing call after the reset, the result."""

    start: Pose
    calls: list[tuple[str, tuple[Any, ...], dict[str, Any]]] = field(default_factory=list)
    steps: int = 0
    outcome: str = ""
    final: tuple[float, float, float] = (math.nan,) * 3


class Recorder:
    """Wraps one Simulator from outside, leaving the package unchanged: instance attributes on its client
    and world shadow `stepSimulation`, the control calls and `reset`, to time the physics and the rebuild
    and to log each trial's calls for the replay. Reads no private state."""

    def __init__(self, simulator: Simulator) -> None:
        world, client = simulator.world, simulator.world.client
        self.trials: list[TrialLog] = []
        self.step_seconds = self.reset_seconds = 0.0
        self._recording = False
        self._step, self._reset = client.stepSimulation, world.reset
        client.stepSimulation = self._timed_step
        for name in CONTROL_CALLS:
            setattr(client, name, self._logged(name, getattr(client, name)))
        world.reset = self._timed_reset  # type: ignore[method-assign]

    def _timed_step(self) -> None:
        if not self._recording:  # the steps that empty contact caches inside world.reset belong to the reset
            self._step()
            return
        self.trials[-1].calls.append(("stepSimulation", (), {}))
        self.trials[-1].steps += 1
        start = time.perf_counter()
        self._step()
        self.step_seconds += time.perf_counter() - start

    def _logged(self, name: str, call: Callable[..., Any]) -> Callable[..., Any]:
        def logged(*args: Any, **kwargs: Any) -> Any:
            if self._recording:  # the gripper's own calls while being placed belong to the reset
                self.trials[-1].calls.append((name, args, kwargs))
            return call(*args, **kwargs)

        return logged

    def _timed_reset(self, tcp: Pose) -> None:
        self._recording = False
        start = time.perf_counter()
        self._reset(tcp)
        self.reset_seconds += time.perf_counter() - start
        self.trials.append(TrialLog(tcp))
        self._recording = True


@dataclass
class Instrumented:
    """The trials of one instrumented run and where its wall time went."""

    trials: list[TrialLog]
    wall: float
    step_seconds: float
    reset_seconds: float


def instrumented_run(spec: SceneSpec, ids: list[int], stream: int = 0) -> Instrumented:
    """The trials of `ids` of seed `stream` (0: collection's, 1: fresh evaluation grasps') through
    `Simulator.run` (what a worker runs per chunk), timed from outside."""
    from graspexp.sim.simulator import Simulator

    with Simulator(spec) as simulator:
        recorder = Recorder(simulator)
        start = time.perf_counter()
        rows = list(simulator.run(ids, stream))
        wall = time.perf_counter() - start
    for trial, row in zip(recorder.trials, rows, strict=True):
        trial.outcome, trial.final = row["outcome"], (row["final_x"], row["final_y"], row["final_z"])
    return Instrumented(recorder.trials, wall, recorder.step_seconds, recorder.reset_seconds)


@dataclass
class Replay:
    physics: Timed
    rebuild: Timed  # all the trials' world.reset calls
    max_deviation: float  # m between a replayed trial's final object position and the real trial's


def replay(spec: SceneSpec, trials: list[TrialLog]) -> Replay:
    """Physics only: for each trial, `world.reset` (timed apart) and then exactly its steps and control
    calls, bound once to the client, with no framework code between them. Same scene, same contacts."""
    from graspexp.sim.simulator import Simulator

    with Simulator(spec) as simulator:
        world, client = simulator.world, simulator.world.client
        bound = {name: getattr(client, name) for name in ("stepSimulation", *CONTROL_CALLS)}
        scripts = [[(bound[name], args, kwargs) for name, args, kwargs in trial.calls] for trial in trials]
        physics = rebuild = Timed(0.0, 0.0)
        deviation = 0.0
        for trial, script in zip(trials, scripts, strict=True):
            start = Timed(time.perf_counter(), time.process_time())
            world.reset(trial.start)
            reset_done = Timed(time.perf_counter(), time.process_time())
            for call, args, kwargs in script:
                call(*args, **kwargs)
            end = Timed(time.perf_counter(), time.process_time())
            physics, rebuild = physics + (end - reset_done), rebuild + (reset_done - start)
            deviation = max(deviation, math.dist(world.object.frame().position, trial.final))
    return Replay(physics, rebuild, deviation)


def free_hanging_rate(spec: SceneSpec, start: Pose, steps: int = 1000) -> float:
    """Steps/s of the open hand hanging at a start pose: no grasp contacts, so faster than real trials."""
    from graspexp.sim.simulator import Simulator

    with Simulator(spec) as simulator:
        simulator.world.reset(start)
        step = simulator.world.client.stepSimulation
        begin = time.perf_counter()
        for _ in range(steps):
            step()
        return steps / (time.perf_counter() - begin)

"""A stage's CPU seconds count its worker processes, those it waited for and those still alive."""

from __future__ import annotations

import multiprocessing as mp
import time

from graspexp.core.clock import Clock, tree_cpu


def burn(seconds: float, then_wait: float = 0.0) -> None:
    """Use `seconds` of CPU (however busy the machine), then idle for `then_wait`."""
    while time.process_time() < seconds:
        pass
    time.sleep(then_wait)


def test_the_cpu_of_finished_and_of_live_workers_is_counted() -> None:
    ctx = mp.get_context("spawn")
    with Clock() as clock:
        finished = ctx.Process(target=burn, args=(0.5,))
        finished.start()
        finished.join()
        alive = ctx.Process(target=burn, args=(0.6, 60.0))  # a pool worker outliving the call
        alive.start()
        # /proc counts CPU in sampled ticks, a little behind process_time(): wait for most of the 0.6 s
        while alive.is_alive() and tree_cpu().get(alive.pid, 0.0) < 0.5:
            time.sleep(0.05)
        assert alive.is_alive()  # still running: its CPU is counted live, not as a waited-for child's
    alive.kill()
    assert clock.cpu >= 1.0 and clock.wall > 0


def test_a_worker_spanning_two_clocks_counts_in_each_only_what_it_used_meanwhile() -> None:
    # A pool that outlives a stage (the fresh grasps simulated during training): live at the first clock's end,
    # waited for before the second's, where its whole CPU is in this process's waited-for children.
    ctx = mp.get_context("spawn")
    worker = ctx.Process(target=burn, args=(1.2,))
    with Clock() as first:
        worker.start()
        while worker.is_alive() and tree_cpu().get(worker.pid, 0.0) < 0.4:
            time.sleep(0.05)
    with Clock() as second:
        worker.join()
    assert worker.exitcode == 0
    assert 0.3 <= first.cpu and 0.2 <= second.cpu < 1.0  # the worker's 1.2 s once, not its first part twice
    assert first.cpu + second.cpu < 1.6

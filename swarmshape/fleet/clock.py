"""Fleet time and loop pacing: every fleet process steps on the wall clock, optionally sped up.

A real fleet runs in real time. A simulated one may run ``time_scale`` fleet
seconds per wall second (every process of it with the same scale), so a
300 s mission takes 300 / ``time_scale`` s of wall time; each process's loop
is paced by a :class:`Pacer`, which also measures how long each step's work
took and counts the steps whose work overran the period.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable

import numpy as np

__all__ = ["FleetClock", "Pacer", "parent_alive", "MAX_TIME_SCALE"]

#: Fastest a simulated fleet may run (fleet seconds per wall second).
MAX_TIME_SCALE = 20.0
#: Step durations kept for the percentiles (the most recent).
DURATION_SAMPLES = 8192


class FleetClock:
    """Fleet seconds since the clock was made: ``time_scale`` × the wall seconds elapsed.

    Parameters
    ----------
    time_scale
        Fleet seconds per wall second (1 on real robots).
    wall
        The wall clock (monotonic seconds).
    """

    def __init__(self, time_scale: float = 1.0, wall: Callable[[], float] = time.monotonic):
        if not (math.isfinite(time_scale) and 0 < time_scale <= MAX_TIME_SCALE):
            raise ValueError(f"time_scale must be in (0, {MAX_TIME_SCALE:g}], got {time_scale}")
        self.time_scale = time_scale
        self.wall = wall
        self.t0_ = wall()

    def now(self) -> float:
        """Fleet time [s]."""
        return (self.wall() - self.t0_) * self.time_scale

    def wall_seconds(self, fleet_seconds: float) -> float:
        """The wall time a span of fleet time takes [s]."""
        return fleet_seconds / self.time_scale

    def sleep_until(self, t: float) -> None:
        """Sleep until fleet time ``t`` (returns at once when it has passed)."""
        wait = (t - self.now()) / self.time_scale
        if wait > 0:
            time.sleep(wait)


class Pacer:
    """Paces a loop to one step every ``period`` fleet seconds; measures each step's work.

    Call :meth:`tick` at the start of a step's work and :meth:`wait` at its
    end. A step whose work outlasted the period is an overrun; the next step
    then starts at once, and the schedule restarts from now rather than
    catching up.
    """

    def __init__(self, clock: FleetClock, period: float):
        self.clock = clock
        self.period = period
        self.next_ = clock.now()
        self.started_ = self.next_
        self.overruns_ = 0
        self.steps_ = 0
        self.durations_ = np.full(DURATION_SAMPLES, np.nan)

    def tick(self) -> float:
        """Start a step's work; the fleet time now."""
        self.started_ = self.clock.now()
        return self.started_

    def wait(self) -> None:
        """End the step's work and sleep until the next step is due."""
        now = self.clock.now()
        work = now - self.started_
        self.durations_[self.steps_ % DURATION_SAMPLES] = self.clock.wall_seconds(work)
        self.steps_ += 1
        self.next_ += self.period
        if work > self.period:
            self.overruns_ += 1
        if now > self.next_:
            self.next_ = now
            return
        self.clock.sleep_until(self.next_)

    @property
    def overruns(self) -> int:
        """Steps whose work took longer than the period."""
        return self.overruns_

    def summary(self, prefix: str = "cycle") -> dict:
        """Steps, work time p50/p99 [wall ms] and overruns, keys prefixed by ``prefix``."""
        d = self.durations_[np.isfinite(self.durations_)]
        p50, p99 = (float(v) * 1e3 for v in np.percentile(d, (50, 99))) if len(d) else (math.nan, math.nan)
        return {f"{prefix}_steps": self.steps_, f"{prefix}_work_p50_ms": p50, f"{prefix}_work_p99_ms": p99,
                f"{prefix}_overruns": self.overruns_}


def parent_alive(pid: int | None) -> bool:
    """Whether the process that started this one (``pid``) is still its parent (True when ``pid`` is None).

    A fleet process started by ``swarmshape fleet up`` checks this every
    step and leaves when the launcher is gone, so none runs on as an orphan
    whatever killed the launcher.
    """
    return pid is None or os.getppid() == pid

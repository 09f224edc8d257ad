"""Time of the simulated (stateful) water bodies: the pool, the ripples, their floating bodies and the particle
fluid.

- ``SceneClock``: a body's own time 0 is the clock time of its first step, and pauses are not simulated, so their
  stamps map the same way.
- ``steps_at``: the one time-quantisation rule of every fixed-step model: the state for a requested time t is the
  last step whose time is not after t (within TIME_RESOLUTION). Never rounded past itself, so a later request is
  never "in the past" of the state a former one produced.
"""
from __future__ import annotations

import math

TIME_RESOLUTION = 1e-9
"""s: ROS time is a whole number of nanoseconds; times closer than this are the same time (so t = n dt summed in
float64, a few ulps off, is still n steps)."""


def steps_at(t: float, dt: float) -> int:
    """Number of whole fixed steps of ``dt`` that fit in ``t`` (>= 0): n with n dt <= t + TIME_RESOLUTION."""
    return max(0, int(math.floor((t + TIME_RESOLUTION) / dt)))


def check_not_before(t: float, current: float) -> None:
    """Refuse a request for a time before the model's current time (by more than TIME_RESOLUTION)."""
    if t < current - TIME_RESOLUTION:
        raise ValueError(f"cannot go back in time: t = {t} < current {current}")


class SceneClock:
    def __init__(self):
        self.start: float | None = None

    def target(self, now: float) -> float:
        """The body's own time at clock time ``now``; the first call starts the clock (so it returns 0)."""
        if self.start is None:
            self.start = now
        return now - self.start

    def clock_time(self, own_t: float) -> float:
        """Clock time of the body's own time ``own_t`` (its stamp)."""
        return (0.0 if self.start is None else self.start) + own_t

    def resume(self, paused_for: float) -> None:
        """After a pause of ``paused_for`` seconds the body goes on where it stopped."""
        if self.start is not None:
            self.start += max(0.0, paused_for)

    def restart(self) -> None:
        """The next step is time 0 again (a new or reset body)."""
        self.start = None

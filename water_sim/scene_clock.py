"""The clock of a simulated (stateful) water body: its own time 0 is the clock time of its first step, and pauses
are not simulated. Used by the pool, the ripples and the particle fluid, so their stamps map the same way."""
from __future__ import annotations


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

"""Benchmarks: ``python -m water_sim.bench <what> [--json]``.

Each benchmark prints, per size, the median milliseconds of the optimised code and of a plain reference
implementation measured in the same run; with ``--json`` one JSON object per line:
{"bench": name, "n": size, "median_ms": ..., "reference_median_ms": ... or null, "repeats": ...}.
"""
import json
import statistics
import time
from dataclasses import dataclass, field
from typing import Callable


@dataclass(frozen=True)
class BenchResult:
    bench: str
    n: int
    median_ms: float
    reference_median_ms: float | None
    repeats: int
    note: str = ""
    extra: dict = field(default_factory=dict)
    """More measured values of the row (e.g. rates), added to its JSON object."""
    unit: str = "ms"
    """Of median_ms in the text form (the soak's rows report MB/min, Hz)."""

    def as_json(self) -> str:
        return json.dumps({"bench": self.bench, "n": self.n, "median_ms": round(self.median_ms, 4),
                           "reference_median_ms": (None if self.reference_median_ms is None
                                                   else round(self.reference_median_ms, 4)),
                           "repeats": self.repeats, **self.extra})

    def as_text(self) -> str:
        if self.reference_median_ms is None:
            ref = "reference       -"
        else:
            ref = (f"reference {self.reference_median_ms:9.3f} ms   "
                   f"speed-up {self.reference_median_ms / self.median_ms:6.1f}x")
        return f"{self.bench:<18} n={self.n:<7} {self.median_ms:9.3f} {self.unit}   {ref}   {self.note}".rstrip()


def median_ms(fn: Callable[[int], object], repeats: int, warmup: int = 2) -> float:
    """Median wall time of fn(i) over ``repeats`` calls (i = call index, so callers can vary inputs)."""
    for i in range(warmup):
        fn(-1 - i)
    times = []
    for i in range(repeats):
        start = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)

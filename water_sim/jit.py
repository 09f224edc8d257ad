"""numba helpers shared by the surfaces and the particles."""
from __future__ import annotations

import types


def serial_twin(func):
    """A copy of a kernel's Python function under its own name, for its serial build. numba names a cache entry by
    module, qualified name and line (and signature), not by the ``parallel`` option, so a serial and a parallel
    build of one function would share one entry: whichever compiled first would be loaded for both in every later
    process (measured: 3D WCSPH at 16k particles ran its serial build, 14.3 ms a step instead of 7.5 ms)."""
    twin = types.FunctionType(func.__code__, func.__globals__, func.__name__ + "_serial", func.__defaults__,
                              func.__closure__)
    twin.__qualname__ = func.__qualname__ + "_serial"
    return twin

"""water_sim: real-time water surface simulation (ocean, pool, particles, optics) with a ROS 2 adapter.

The numerical core (``water_sim.surfaces`` and friends) imports neither rclpy nor rerun.
"""
import os as _os

# numba (OpenMP) and FFTW threads in one process spin against each other unless OpenMP waits
# passively (measured 0.42 ms -> 8 ms per N=256 frame, docs/performance.md, section Threads). It must be
# set before either library starts its threads, so it is set here, on first import of the package.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

"""Particle (SPH) water: Mueller 2003 kernels, a uniform-grid neighbour search, Akinci 2012 boundary particles,
WCSPH (Becker & Teschner 2007), Position Based Fluids (Macklin & Mueller 2013) and the thesis's Lennard-Jones
baseline, behind ``ParticleFluid(SPHConfig(...))``. Plain numpy/numba; no ROS or viewer imports.
The two public names are imported lazily so the kernels and the grid load without the solvers."""

__all__ = ["ParticleFluid", "SPHConfig"]


def __getattr__(name):
    if name == "ParticleFluid":
        from water_sim.particles.fluid import ParticleFluid
        return ParticleFluid
    if name == "SPHConfig":
        from water_sim.particles.scenes import SPHConfig
        return SPHConfig
    raise AttributeError(name)

"""The particle solvers by name (``sph.solver``). Each solver module defines its solver class with a nested
``Settings`` config (its own tuning parameters, ``sph.<name>.<field>``) and ``from_scene(geometry, config)``;
adding a solver is that module plus one line here."""
from water_sim.registry import Registry

SOLVERS = Registry("particle solver")
SOLVERS.register("wcsph", "water_sim.particles.wcsph:WCSPH")
SOLVERS.register("pbf", "water_sim.particles.pbf:PBF")
SOLVERS.register("dfsph", "water_sim.particles.dfsph:DFSPH")
SOLVERS.register("lennard_jones", "water_sim.particles.lennard_jones:LennardJones")

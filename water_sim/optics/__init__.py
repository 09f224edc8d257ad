"""Light through the water surface: Fresnel transmission, Snell refraction and caustics on submerged planes.
Plain numpy + numba (no rclpy, no rerun)."""
from water_sim.optics.caustics import ReceiverGrid, caustics_from_grid, caustics_on_plane
from water_sim.optics.fresnel import reflectance, reflectance_sp, refract, transmittance

__all__ = ["ReceiverGrid", "caustics_from_grid", "caustics_on_plane", "reflectance", "reflectance_sp", "refract",
           "transmittance"]

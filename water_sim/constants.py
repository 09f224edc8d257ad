"""Physical constants, SI units, one place for the whole package."""

GRAVITY = 9.81
"""Standard gravity used by the published check values (m/s^2)."""

WATER_DENSITY = 1000.0
"""Density of water (kg/m^3); 9810 Pa/m hydrostatic gradient with GRAVITY."""

SURFACE_TENSION = 0.0728
"""Surface tension of clean water at 20 C (N/m)."""

WATER_REFRACTIVE_INDEX = 1.333
"""Refractive index of water for visible light."""

PM_WIND_HEIGHT_FACTOR = 1.026
"""U19.5 = 1.026 U10 (Stewart, Introduction to Physical Oceanography, 2008, ch. 16)."""

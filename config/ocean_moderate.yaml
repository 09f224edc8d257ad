# Moderate sea: fetch-limited JONSWAP, U10 = 12 m/s over 150 km (peak period 7.6 s, peak wavelength 89 m),
# Mitsuyasu spreading.
# ocean_node --ros-args --params-file config/ocean_moderate.yaml
/**:
  ros__parameters:
    ocean.model: fft
    ocean.spectrum: jonswap
    ocean.wind_speed: 12.0
    ocean.wind_direction: 0.5
    ocean.fetch: 150000.0
    ocean.spreading: mitsuyasu
    ocean.depth: 0.0
    ocean.choppiness: 1.0
    ocean.seed: 2
    ocean.grid_size: 256
    ocean.patch_size: 512.0   # ~6 peak wavelengths, 2 m cells
    publish_rate: 30.0
    frame_id: world

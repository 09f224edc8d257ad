# Calm sea: fully developed Pierson-Moskowitz sea at U10 = 5 m/s (Hs 0.56 m, Tp 3.75 s, peak wavelength 22 m).
# ocean_node --ros-args --params-file config/ocean_calm.yaml
/**:
  ros__parameters:
    ocean.model: fft
    ocean.spectrum: pierson_moskowitz
    ocean.wind_speed: 5.0
    ocean.wind_direction: 0.0
    ocean.spreading: cos2s
    ocean.spreading_s: 10.0
    ocean.depth: 0.0          # deep water
    ocean.choppiness: 0.8
    ocean.seed: 1
    ocean.grid_size: 256
    ocean.patch_size: 128.0   # ~6 peak wavelengths, 0.5 m cells
    publish_rate: 30.0
    frame_id: world

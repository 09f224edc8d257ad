# Storm sea: JONSWAP by Hs = 8 m and Tp = 13 s (DNV-RP-C205; gamma from the DNV rule: 1.59), peak wavelength
# 264 m, narrow cos-2s spreading.
# ocean_node --ros-args --params-file config/ocean_storm.yaml
/**:
  ros__parameters:
    ocean.model: fft
    ocean.spectrum: jonswap_dnv
    ocean.hs: 8.0
    ocean.tp: 13.0
    ocean.gamma: 0.0          # 0 = DNV rule from Hs, Tp
    ocean.wind_speed: 25.0    # used by the spreading's peak (not by jonswap_dnv's level)
    ocean.wind_direction: 0.0
    ocean.spreading: cos2s
    ocean.spreading_s: 6.0
    ocean.depth: 0.0
    ocean.choppiness: 1.0
    ocean.seed: 3
    ocean.grid_size: 256
    ocean.patch_size: 1500.0  # ~6 peak wavelengths, 5.9 m cells
    publish_rate: 30.0
    frame_id: world

# An interactive pool next to the ocean: 10 m x 6 m, 1 m deep (waves at sqrt(g h) = 3.1 m/s), 5 cm cells,
# reflecting walls; ripples on a 64 m square of the ocean. Disturb with the `disturb` service (targets "pool",
# "ocean"), drop bodies with `spawn_body`.
# ocean_node --ros-args --params-file config/pool.yaml
/**:
  ros__parameters:
    pool.enabled: true
    pool.size_x: 10.0
    pool.size_y: 6.0
    pool.resolution: 0.05
    pool.depth: 1.0
    pool.damping: 0.1
    pool.boundary: reflect
    pool.origin_x: 150.0      # minimum corner in frame_id, beside the 256 m ocean patch centred on the origin
    pool.origin_y: -3.0
    ocean.ripples.enabled: true
    ocean.ripples.extent: 64.0
    ocean.ripples.depth: 2.0
    publish_rate: 30.0
    frame_id: world

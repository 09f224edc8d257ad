# The test scene (README's main command): every model at once, logged to Rerun.
#   python -m water_sim.scene --duration 20 --save scene.rrd --serve      (no ROS; reads this file)
#   ocean_node --ros-args --params-file config/test_scene.yaml             (the node logs the same scene)
# An FFT ocean (moderate sea) with ripples and two floating bodies; beside it a 10 m x 6 m pool where bodies are
# dropped and the water is tapped on a script; a 2D SPH dam break hitting a box; caustics and shadows on both
# floors and on the bodies; an underwater camera in the pool looking at the sunk block.
/**:
  ros__parameters:
    ocean.model: fft
    ocean.spectrum: jonswap
    ocean.wind_speed: 12.0
    ocean.wind_direction: 0.5
    ocean.fetch: 150000.0
    ocean.spreading: mitsuyasu
    ocean.choppiness: 1.0
    ocean.seed: 2
    ocean.grid_size: 128
    ocean.patch_size: 256.0     # 2 m cells, ~3 peak wavelengths
    ocean.ripples.enabled: true
    ocean.ripples.extent: 64.0
    ocean.ripples.depth: 2.0
    pool.enabled: true
    pool.size_x: 10.0
    pool.size_y: 6.0
    pool.resolution: 0.05
    pool.depth: 1.0
    pool.damping: 0.1
    pool.boundary: reflect
    pool.origin_x: 150.0        # beside the ocean patch (centred on the origin)
    pool.origin_y: -3.0
    sph.enabled: true
    sph.scene: dam_break
    sph.solver: pbf            # 1/60 s frames: faster than real time at this size
    sph.dimensions: 2
    sph.particle_spacing: 0.01  # 1250 particles: a = 0.25 m, 2a = 0.5 m
    sph.column_width: 0.25
    sph.column_height: 0.5
    sph.tank_length: 1.25
    sph.tank_height: 0.6
    sph.origin_x: 150.0
    sph.origin_y: 6.0
    sph.origin_z: -1.0
    sph.obstacle_x: 0.8         # a 5 cm x 10 cm box in the surge's path
    sph.obstacle_width: 0.05
    sph.obstacle_height: 0.1
    scene.script: true
    scene.sun_elevation: 60.0
    scene.sun_azimuth: 30.0
    scene.ocean_floor_depth: 10.0
    scene.absorption_scale: 1.0  # pure water (Pope & Fry 1997)
    caustics.enabled: true       # topics caustics/ocean/image, caustics/pool/image
    caustics.resolution: 200     # the pool's 5 cm cells; 1.28 m bins on the ocean floor
    camera.enabled: true         # topics camera/image, camera/camera_info, camera/pose
    camera.surface: pool
    camera.position_x: 151.0
    camera.position_y: 0.0
    camera.position_z: -0.5
    camera.yaw: 0.0
    camera.pitch: -15.0
    camera.fov: 90.0
    camera.rate: 5.0
    rerun.rate: 10.0
    publish_rate: 30.0
    frame_id: world

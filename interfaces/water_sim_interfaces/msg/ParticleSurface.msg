# The water surface of the particle fluid (topic sph/surface): a triangle mesh in header.frame_id (z up, m),
# stamped with the simulated time of the particle state it was made from (that of the sph/particles message of
# the same state). 3D: the closed boundary of the fluid (splashsurf). 2D (the x-z plane): the fluid's outline
# extruded one particle spacing in y around the plane of the particles.
# Flat arrays, not geometry_msgs/Point[]: a mesh of 10^5 vertices converts in milliseconds this way (a Point
# object per vertex costs about a second in rclpy).
std_msgs/Header header
float32[] vertices        # x0 y0 z0 x1 y1 z1 ... (m)
uint32[] triangles        # three vertex indices per triangle, counter-clockwise seen from the air (normals out of the water)
float64 enclosed          # 3D: the volume the mesh encloses (m^3); 2D: the area of the fluid's x-z section (m^2)

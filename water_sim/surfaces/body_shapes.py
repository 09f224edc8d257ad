"""The rigid shapes a floating body can have, in their own frame (centre of mass at the origin, uniform density).

Each shape is one small class: its volume, its principal moments of inertia, its bounding radius, the points its
contacts are tested with, and a kind code for the numba kernels (``vertical_chord``, ``signed_distance``) that
intersect it with vertical lines (the water columns) and measure penetration. Adding a shape: a class here, its
two branches in those kernels, and one ``SHAPES.register`` line.

Body frame: x forward (a hull's length), y left, z up (REP-103). Quaternions are (x, y, z, w), as in
geometry_msgs/Quaternion.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from water_sim.registry import Registry

SPHERE, BOX, CYLINDER = 0, 1, 2


class Sphere:
    """size = (radius,)."""
    kind = SPHERE
    size_count = 1
    size_help = "radius"

    @staticmethod
    def volume(size) -> float:
        return 4.0 / 3.0 * math.pi * size[0] ** 3

    @staticmethod
    def inertia(size, mass: float) -> np.ndarray:
        return np.full(3, 0.4 * mass * size[0] ** 2)

    @staticmethod
    def half_extent(size) -> np.ndarray:
        return np.full(3, float(size[0]))

    @staticmethod
    def contact_points(size) -> np.ndarray:
        return np.zeros((0, 3))   # contacts of a sphere are exact (signed distance of its centre)



class Box:
    """size = (lx, ly, lz), full edge lengths."""
    kind = BOX
    size_count = 3
    size_help = "full edge lengths lx, ly, lz"

    @staticmethod
    def volume(size) -> float:
        return float(size[0] * size[1] * size[2])

    @staticmethod
    def inertia(size, mass: float) -> np.ndarray:
        lx, ly, lz = size
        return mass / 12.0 * np.array([ly * ly + lz * lz, lx * lx + lz * lz, lx * lx + ly * ly])

    @staticmethod
    def half_extent(size) -> np.ndarray:
        return 0.5 * np.asarray(size, dtype=np.float64)

    @staticmethod
    def contact_points(size) -> np.ndarray:
        """Corners, edge midpoints and face centres: 26 points (the 3^3 lattice without the centre)."""
        h = 0.5 * np.asarray(size, dtype=np.float64)
        grid = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
                         if (a, b, c) != (0, 0, 0)], dtype=np.float64)
        return grid * h



class Cylinder:
    """size = (radius, length), axis along the body's x (a round hull or pontoon; spawn it rotated for a spar)."""
    kind = CYLINDER
    size_count = 2
    size_help = "radius, length (axis along the body's x)"

    @staticmethod
    def volume(size) -> float:
        return math.pi * size[0] ** 2 * size[1]

    @staticmethod
    def inertia(size, mass: float) -> np.ndarray:
        r, length = size
        across = mass * (3.0 * r * r + length * length) / 12.0
        return np.array([0.5 * mass * r * r, across, across])

    @staticmethod
    def half_extent(size) -> np.ndarray:
        return np.array([0.5 * size[1], size[0], size[0]], dtype=np.float64)

    @staticmethod
    def contact_points(size) -> np.ndarray:
        """Two rims of 12 points each, their centres and a ring of 12 at mid-length."""
        r, length = size
        a = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
        pts = [(x, r * math.cos(t), r * math.sin(t)) for x in (-0.5 * length, 0.0, 0.5 * length) for t in a]
        pts += [(-0.5 * length, 0.0, 0.0), (0.5 * length, 0.0, 0.0)]
        return np.array(pts, dtype=np.float64)



SHAPES = Registry("body shape")
SHAPES.register("sphere", Sphere)
SHAPES.register("box", Box)
SHAPES.register("cylinder", Cylinder)


def shape_params(kind: int, size) -> np.ndarray:
    """The (3,) float64 parameters the kernels read: sphere (r, -, -), box half edges, cylinder (r, L/2, -)."""
    size = np.asarray(size, dtype=np.float64)
    if kind == SPHERE:
        return np.array([size[0], 0.0, 0.0])
    if kind == BOX:
        return 0.5 * size
    return np.array([size[0], 0.5 * size[1], 0.0])


# --- rotations ----------------------------------------------------------------------------------------------------

def quaternion_matrix(q) -> np.ndarray:
    """Rotation matrix (body -> world) of the unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(c) for c in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotate_quaternion(q, omega, dt: float) -> np.ndarray:
    """q advanced by the world-frame angular velocity omega over dt: exp(omega dt / 2) (x) q, renormalised (the
    rotation by the angle |omega| dt is exact for a constant omega)."""
    angle = float(np.linalg.norm(omega)) * dt
    if angle < 1e-15:
        return np.asarray(q, dtype=np.float64)
    axis = np.asarray(omega, dtype=np.float64) / np.linalg.norm(omega)
    s, c = math.sin(0.5 * angle), math.cos(0.5 * angle)
    ax, ay, az = axis * s
    x, y, z, w = q
    out = np.array([c * x + ax * w + ay * z - az * y,
                    c * y - ax * z + ay * w + az * x,
                    c * z + ax * y - ay * x + az * w,
                    c * w - ax * x - ay * y - az * z])
    return out / np.linalg.norm(out)


def euler_from_quaternion(q) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad (rotation x, then y, then z, about the fixed axes: R = Rz Ry Rx)."""
    m = quaternion_matrix(q)
    pitch = math.asin(max(-1.0, min(1.0, -m[2, 0])))
    return math.atan2(m[2, 1], m[2, 2]), pitch, math.atan2(m[1, 0], m[0, 0])


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy])


# --- kernels ------------------------------------------------------------------------------------------------------

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@nb.njit(inline="always", **_JIT)
def _slab(o, d, h, lo, hi):
    """(lo, hi) of the line o + t d clipped to the slab |x| <= h; (inf, -inf) where it misses it."""
    if abs(d) < 1e-12:
        if abs(o) > h:
            return np.inf, -np.inf
        return lo, hi
    t0, t1 = (-h - o) / d, (h - o) / d
    if t0 > t1:
        t0, t1 = t1, t0
    return max(lo, t0), min(hi, t1)


@nb.njit(**_JIT)
def vertical_chord(kind, p, rot, cx, cy, cz, x, y):
    """(z_low, z_high) where the vertical line through (x, y) crosses the body (world z), or (inf, -inf) where it
    misses. rot: body -> world (3, 3); the line o + t e_z in the body frame is o' + t d' with d' = rot^T e_z."""
    ox = rot[0, 0] * (x - cx) + rot[1, 0] * (y - cy) - rot[2, 0] * cz
    oy = rot[0, 1] * (x - cx) + rot[1, 1] * (y - cy) - rot[2, 1] * cz
    oz = rot[0, 2] * (x - cx) + rot[1, 2] * (y - cy) - rot[2, 2] * cz
    dx, dy, dz = rot[2, 0], rot[2, 1], rot[2, 2]
    lo, hi = -np.inf, np.inf
    if kind == SPHERE:
        b = ox * dx + oy * dy + oz * dz
        c = ox * ox + oy * oy + oz * oz - p[0] * p[0]
        disc = b * b - c
        if disc <= 0.0:
            return np.inf, -np.inf
        s = math.sqrt(disc)
        return -b - s, -b + s
    if kind == BOX:
        lo, hi = _slab(ox, dx, p[0], lo, hi)
        lo, hi = _slab(oy, dy, p[1], lo, hi)
        lo, hi = _slab(oz, dz, p[2], lo, hi)
        if lo >= hi:
            return np.inf, -np.inf
        return lo, hi
    # cylinder, axis x: (oy + t dy)^2 + (oz + t dz)^2 <= r^2 and |ox + t dx| <= L/2
    a = dy * dy + dz * dz
    b = oy * dy + oz * dz
    c = oy * oy + oz * oz - p[0] * p[0]
    if a < 1e-12:
        if c > 0.0:
            return np.inf, -np.inf
    else:
        disc = b * b - a * c
        if disc <= 0.0:
            return np.inf, -np.inf
        s = math.sqrt(disc)
        lo, hi = (-b - s) / a, (-b + s) / a
    lo, hi = _slab(ox, dx, p[1], lo, hi)
    if lo >= hi:
        return np.inf, -np.inf
    return lo, hi


@nb.njit(**_JIT)
def signed_distance(kind, p, x, y, z):
    """Signed distance of the body-frame point (x, y, z) to the shape's surface (< 0 inside); exact for the
    sphere and outside the box, a lower bound elsewhere (enough for contacts: depth and normal by its gradient)."""
    if kind == SPHERE:
        return math.sqrt(x * x + y * y + z * z) - p[0]
    if kind == BOX:
        qx, qy, qz = abs(x) - p[0], abs(y) - p[1], abs(z) - p[2]
        outside = math.sqrt(max(qx, 0.0) ** 2 + max(qy, 0.0) ** 2 + max(qz, 0.0) ** 2)
        return outside + min(max(qx, max(qy, qz)), 0.0)
    radial = math.sqrt(y * y + z * z) - p[0]
    axial = abs(x) - p[1]
    outside = math.sqrt(max(radial, 0.0) ** 2 + max(axial, 0.0) ** 2)
    return outside + min(max(radial, axial), 0.0)


# --- surface meshes -----------------------------------------------------------------------------------------------

def _grid_triangles(n_u: int, n_v: int, offset: int) -> np.ndarray:
    """Two triangles per quad of an (n_u + 1) x (n_v + 1) vertex grid numbered row-major from ``offset``."""
    tris = []
    for a in range(n_u):
        for b in range(n_v):
            p = offset + a * (n_v + 1) + b
            q = p + n_v + 1
            tris += [(p, q, q + 1), (p, q + 1, p + 1)]
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def surface_mesh(shape: str, size, edge: float) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3), triangles (T, 3)) of the shape's surface in its frame, no edge longer than about
    ``edge``, every triangle wound counter-clockwise seen from outside (its normal points out of the body)."""
    size = np.asarray(size, dtype=np.float64)
    edge = float(edge)
    verts, tris = [], []
    if shape == "box":
        h = 0.5 * size
        for axis in range(3):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            n_u, n_v = (max(1, math.ceil(2.0 * h[k] / edge)) for k in (u, v))
            for sign in (1.0, -1.0):
                a = np.linspace(-h[u], h[u], n_u + 1)
                b = np.linspace(-h[v], h[v], n_v + 1)
                grid = np.zeros(((n_u + 1) * (n_v + 1), 3))
                grid[:, axis] = sign * h[axis]
                grid[:, u] = np.repeat(a, n_v + 1)
                grid[:, v] = np.tile(b, n_u + 1)
                tris.append(_grid_triangles(n_u, n_v, sum(len(x) for x in verts)))
                verts.append(grid)
    elif shape == "sphere":
        r = float(size[0])
        n_lat = max(8, math.ceil(math.pi * r / edge))
        n_lon = 2 * n_lat
        theta = np.linspace(0.0, math.pi, n_lat + 1)
        phi = np.linspace(0.0, 2.0 * math.pi, n_lon + 1)
        t, p = np.meshgrid(theta, phi, indexing="ij")
        grid = r * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(-1, 3)
        verts.append(grid)
        tris.append(_grid_triangles(n_lat, n_lon, 0))
    elif shape == "cylinder":
        r, length = float(size[0]), float(size[1])
        n_seg = max(16, math.ceil(2.0 * math.pi * r / edge))
        n_len = max(1, math.ceil(length / edge))
        n_rad = max(1, math.ceil(r / edge))
        phi = np.linspace(0.0, 2.0 * math.pi, n_seg + 1)
        x = np.linspace(-0.5 * length, 0.5 * length, n_len + 1)
        xx, pp = np.meshgrid(x, phi, indexing="ij")
        verts.append(np.stack([xx, r * np.cos(pp), r * np.sin(pp)], axis=-1).reshape(-1, 3))
        tris.append(_grid_triangles(n_len, n_seg, 0))
        for sign in (1.0, -1.0):
            radii = np.linspace(0.0, r, n_rad + 1)
            rr, pp = np.meshgrid(radii, phi, indexing="ij")
            grid = np.stack([np.full(rr.size, sign * 0.5 * length), (rr * np.cos(pp)).ravel(),
                             (rr * np.sin(pp)).ravel()], axis=-1)
            tris.append(_grid_triangles(n_rad, n_seg, sum(len(v) for v in verts)))
            verts.append(grid)
    else:
        raise ValueError(f"no mesh for shape {shape!r}")
    vertices = np.concatenate(verts)
    triangles = np.concatenate(tris)
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    area2 = np.linalg.norm(normal, axis=1)
    keep = area2 > 1e-12 * edge * edge           # the poles' and the caps' centres' degenerate triangles
    triangles, normal, a, b, c = triangles[keep], normal[keep], a[keep], b[keep], c[keep]
    inward = ((a + b + c) * normal).sum(axis=1) < 0.0   # convex shapes about their centre: outward is away from it
    triangles[inward] = triangles[inward][:, [0, 2, 1]]
    # A polygon inscribed in a circle encloses less than the circle: scale the round directions so the mesh holds
    # the shape's exact volume (its buoyancy when submerged is then exact).
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0
    exact = SHAPES[shape].volume(size)
    if shape == "sphere":
        vertices = vertices * (exact / volume) ** (1.0 / 3.0)
    elif shape == "cylinder":
        vertices = vertices * np.array([1.0, *(2 * [math.sqrt(exact / volume)])])
    return np.ascontiguousarray(vertices), np.ascontiguousarray(triangles)


@nb.njit(inline="always", **_JIT)
def _pressure_triangle(ax, ay, az, bx, by, bz, cx, cy, cz, da, db, dc, gx, gy, gz, out):
    """Hydrostatic pressure rho g d (per unit rho g) on the triangle abc with depths d >= 0 at its corners, linear
    between them: out[0:3] += -(mean d) S, out[3:6] += -(1/12) [(sum d)(sum r) + sum d_i r_i] x S (moment about
    g), with S the triangle's outward area vector; out[6] += (mean d) (-S_z) (its displaced volume in flat water)."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - ax, cy - ay, cz - az
    sx = 0.5 * (uy * vz - uz * vy)
    sy = 0.5 * (uz * vx - ux * vz)
    sz = 0.5 * (ux * vy - uy * vx)
    mean = (da + db + dc) / 3.0
    out[6] -= mean * sz
    out[0] -= mean * sx
    out[1] -= mean * sy
    out[2] -= mean * sz
    rx, ry, rz = ax - gx, ay - gy, az - gz
    qx, qy, qz = bx - gx, by - gy, bz - gz
    tx, ty, tz = cx - gx, cy - gy, cz - gz
    total = da + db + dc
    mx = (total * (rx + qx + tx) + da * rx + db * qx + dc * tx) / 12.0
    my = (total * (ry + qy + ty) + da * ry + db * qy + dc * ty) / 12.0
    mz = (total * (rz + qz + tz) + da * rz + db * qz + dc * tz) / 12.0
    out[3] -= my * sz - mz * sy
    out[4] -= mz * sx - mx * sz
    out[5] -= mx * sy - my * sx


@nb.njit(**_JIT)
def mesh_pressure(points, triangles, depth, gx, gy, gz):
    """Pressure force and moment (per unit rho g) of the water on a closed triangle mesh (world ``points`` (V, 3),
    ``depth`` (V,) = local surface height - z at each vertex), each triangle clipped at its zero-depth line
    (the surface taken planar over a triangle; Kerner, "Water interaction model for boats in video games", 2015):
    (force (3), moment about g (3), displaced volume in flat water)."""
    out = np.zeros(7)
    for t in range(triangles.shape[0]):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        d0, d1, d2 = depth[i], depth[j], depth[k]
        wet = (d0 > 0.0) + (d1 > 0.0) + (d2 > 0.0)
        if wet == 0:
            continue
        if wet == 3:
            _pressure_triangle(points[i, 0], points[i, 1], points[i, 2], points[j, 0], points[j, 1], points[j, 2],
                               points[k, 0], points[k, 1], points[k, 2], d0, d1, d2, gx, gy, gz, out)
            continue
        # rotate the corners so that a is the odd one out (alone wet when wet == 1, alone dry when wet == 2)
        if (d0 > 0.0) == (wet == 1):
            a, b, c = i, j, k
        elif (d1 > 0.0) == (wet == 1):
            a, b, c = j, k, i
        else:
            a, b, c = k, i, j
        da, db, dc = depth[a], depth[b], depth[c]
        sb = da / (da - db)      # where the zero-depth line cuts ab and ac
        sc = da / (da - dc)
        pbx = points[a, 0] + sb * (points[b, 0] - points[a, 0])
        pby = points[a, 1] + sb * (points[b, 1] - points[a, 1])
        pbz = points[a, 2] + sb * (points[b, 2] - points[a, 2])
        pcx = points[a, 0] + sc * (points[c, 0] - points[a, 0])
        pcy = points[a, 1] + sc * (points[c, 1] - points[a, 1])
        pcz = points[a, 2] + sc * (points[c, 2] - points[a, 2])
        if wet == 1:   # the wet tip a, pb, pc
            _pressure_triangle(points[a, 0], points[a, 1], points[a, 2], pbx, pby, pbz, pcx, pcy, pcz, da, 0.0,
                               0.0, gx, gy, gz, out)
        else:          # the wet quad pb, b, c, pc as two triangles
            _pressure_triangle(pbx, pby, pbz, points[b, 0], points[b, 1], points[b, 2], points[c, 0],
                               points[c, 1], points[c, 2], 0.0, db, dc, gx, gy, gz, out)
            _pressure_triangle(pbx, pby, pbz, points[c, 0], points[c, 1], points[c, 2], pcx, pcy, pcz, 0.0, dc,
                               0.0, gx, gy, gz, out)
    return out


@nb.njit(**_JIT)
def mesh_drag(points, triangles, depth, water_velocity, gx, gy, gz, v, w, cd, rho):
    """Quadratic pressure drag on the wet triangles that move into the water (Kerner 2015): -0.5 rho Cd A_wet
    max(0, u_rel . n)^2 n per triangle, u_rel = v + w x r - u_water at its centroid, A_wet its area times the
    share of its corners in the water. Returns (force (3), moment about g (3), d|force|/d|velocity| per axis (3),
    d|moment|/d|angular velocity| per world axis (3)): the slopes the caller treats implicitly."""
    out = np.zeros(12)
    for t in range(triangles.shape[0]):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        wet = (depth[i] > 0.0) + (depth[j] > 0.0) + (depth[k] > 0.0)
        if wet == 0:
            continue
        ax, ay, az = points[i, 0], points[i, 1], points[i, 2]
        ux, uy, uz = points[j, 0] - ax, points[j, 1] - ay, points[j, 2] - az
        vx, vy, vz = points[k, 0] - ax, points[k, 1] - ay, points[k, 2] - az
        sx = 0.5 * (uy * vz - uz * vy)
        sy = 0.5 * (uz * vx - ux * vz)
        sz = 0.5 * (ux * vy - uy * vx)
        area = math.sqrt(sx * sx + sy * sy + sz * sz)
        if area <= 0.0:
            continue
        nx, ny, nz = sx / area, sy / area, sz / area
        rx = (points[i, 0] + points[j, 0] + points[k, 0]) / 3.0 - gx
        ry = (points[i, 1] + points[j, 1] + points[k, 1]) / 3.0 - gy
        rz = (points[i, 2] + points[j, 2] + points[k, 2]) / 3.0 - gz
        wx_ = (water_velocity[i, 0] + water_velocity[j, 0] + water_velocity[k, 0]) / 3.0
        wy_ = (water_velocity[i, 1] + water_velocity[j, 1] + water_velocity[k, 1]) / 3.0
        wz_ = (water_velocity[i, 2] + water_velocity[j, 2] + water_velocity[k, 2]) / 3.0
        relx = v[0] + w[1] * rz - w[2] * ry - wx_
        rely = v[1] + w[2] * rx - w[0] * rz - wy_
        relz = v[2] + w[0] * ry - w[1] * rx - wz_
        vn = relx * nx + rely * ny + relz * nz
        if vn <= 0.0:
            continue
        a_wet = area * wet / 3.0
        f = 0.5 * rho * cd * a_wet * vn * vn
        fx, fy, fz = -f * nx, -f * ny, -f * nz
        out[0] += fx
        out[1] += fy
        out[2] += fz
        out[3] += ry * fz - rz * fy
        out[4] += rz * fx - rx * fz
        out[5] += rx * fy - ry * fx
        slope = rho * cd * a_wet * vn
        out[6] += slope * nx * nx
        out[7] += slope * ny * ny
        out[8] += slope * nz * nz
        mx, my, mz = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx
        out[9] += slope * mx * mx
        out[10] += slope * my * my
        out[11] += slope * mz * mz
    return out

"""Generate the frequency-domain radiation table water_sim/surfaces/data/radiation_coefficients.npz.

Offline tool: it needs capytaine 3.0.0 (BEM, Delhommeau Green function), which is not a dependency of water_sim
and lives in its own virtual environment. Run it with that environment's Python, from the repository root:

    OMP_NUM_THREADS=1 /tmp/capvenv/bin/python scripts/radiation_tables.py                # the table
    OMP_NUM_THREADS=1 /tmp/capvenv/bin/python scripts/radiation_tables.py --convergence  # vs a 2x finer mesh
    OMP_NUM_THREADS=1 /tmp/capvenv/bin/python scripts/radiation_tables.py --reference    # the tests' constants

The table took 963 s wall (655 s CPU) on one core of a shared 2-core machine, --reference 300 s, --convergence
200 s. docs/references.md, section Radiation coefficients, has the method, the ranges and the measured accuracy.

It must not import water_sim (the package venv has no capytaine and this venv has no water_sim). Deep water,
rho = 1000 kg/m^3 and g = 9.81 m/s^2, the values of water_sim.constants WATER_DENSITY and GRAVITY.

Three shape families, each meshed as its wetted surface only (waterline at z = 0), with a lid on the inner
waterplane (irregular-frequency removal) and the shape's symmetries (two reflection planes for the box and the
horizontal cylinder, rotation about z for the sphere):

- sphere of radius R, parameter fill = draft / (2 R), nu = omega^2 R / g, lengths scaled by R;
- box L (x) x B (y), L >= B, draft T, parameters L/B and T/B, nu = omega^2 B / g, lengths scaled by B;
- horizontal circular cylinder, axis along x, radius R, length L, parameters L/(2R) and fill = draft / (2R),
  nu = omega^2 R / g, lengths scaled by R.

Stored per shape: the 5 x 5 added-mass and damping matrices about the waterplane centre O = (0, 0, 0) for the
dofs surge, sway, heave, roll, pitch (capytaine's rigid-body dofs, rotations about O), made dimensionless:
A_ij / (rho a^(3 + r_i + r_j)) and B_ij / (rho omega a^(3 + r_i + r_j)) with a the scale length and r = 0 for a
translation, 1 for a rotation. Keys: <shape>_<parameter> (the axes: sphere_fill; box_lb, box_tb; cylinder_ld,
cylinder_fill), <shape>_nu, <shape>_added_mass and <shape>_damping (float32, shape axes + (n_nu, 5, 5)), dofs,
metadata (capytaine version, mesh resolutions, date, time).
"""
import argparse
import datetime
import sys
import time

import capytaine as cpt
import numpy as np
from capytaine.meshes.symmetric_meshes import ReflectionSymmetricMesh, RotationSymmetricMesh
from capytaine.tools.block_circulant_matrices import NestedBlockCirculantMatrix

RHO = 1000.0   # water_sim.constants.WATER_DENSITY
G = 9.81       # water_sim.constants.GRAVITY
DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch")

OUT = "water_sim/surfaces/data/radiation_coefficients.npz"

# Table axes.
SPHERE_FILL = np.round(np.linspace(0.05, 0.95, 19), 4)
SPHERE_NU = np.geomspace(0.02, 8.0, 30)
BOX_LB = np.array([1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0])
BOX_TB = np.array([0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5])
BOX_NU = np.geomspace(0.02, 8.0, 24)
CYL_LD = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0])
CYL_FILL = np.round(np.linspace(0.1, 0.9, 9), 4)
CYL_NU = np.geomspace(0.02, 8.0, 18)

# Mesh resolution, lengths in units of the scale length a: the panels' largest edge is at most h and at most the
# wavelength 2 pi / nu over per_wave (--convergence halves both); along x up to x_aspect times longer on long
# bodies; lid panels lid_factor times the hull's; node clustering blend (0 uniform, 1 cosine); richardson: the
# value is 2 A(h) - A(2 h) (the sphere's O(h) convergence is clean).
RESOLUTION = {
    "sphere": {"h": 0.12, "per_wave": 6.0, "x_aspect": 1.0, "lid_factor": 1.0, "blend": 0.5, "richardson": True},
    "box": {"h": 0.2, "per_wave": 5.0, "x_aspect": 2.0, "lid_factor": 2.0, "blend": 1.0},
    "cylinder": {"h": 0.2, "per_wave": 5.0, "x_aspect": 2.0, "lid_factor": 2.0, "blend": 0.5},
}
LID_FROM = 0.5   # lid (irregular-frequency removal) from this fraction of capytaine's first-irregular estimate

SOLVER = None


def _solver():
    global SOLVER
    if SOLVER is None:
        SOLVER = cpt.BEMSolver()
    return SOLVER


# ------------------------------------------------------------------------------------------------ spacing, grids

def _nodes(n, a, b, cluster, blend):
    """n + 1 nodes from a to b, clustered at 'a', 'b', 'both' or 'none': a cosine spacing blended with the
    uniform one (blend 0: uniform, 1: full cosine)."""
    t = np.linspace(0.0, 1.0, n + 1)
    if cluster == "a":
        s = 1.0 - np.cos(0.5 * np.pi * t)
    elif cluster == "b":
        s = np.sin(0.5 * np.pi * t)
    elif cluster == "both":
        s = 0.5 * (1.0 - np.cos(np.pi * t))
    else:
        s = t
    s = (1.0 - blend) * t + blend * s
    return a + (b - a) * s


def _count(length, h, cluster, blend, minimum=1):
    """Panels needed so that the largest step of _nodes is <= h."""
    stretch = 1.0 if cluster == "none" else 1.0 + blend * (0.5 * np.pi - 1.0)   # the largest step's growth
    return max(minimum, int(np.ceil(length * stretch / h - 1e-9)))


def _patch(points, outward):
    """Quad mesh of a structured grid points[i, j] (shape (n+1, m+1, 3)), faces oriented with their normals
    along outward(centres) (a function returning a direction per face centre)."""
    n, m = points.shape[0] - 1, points.shape[1] - 1
    vertices = points.reshape(-1, 3)
    idx = np.arange((n + 1) * (m + 1)).reshape(n + 1, m + 1)
    faces = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    p = vertices[faces]
    normals = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    wanted = outward(p.mean(axis=1))
    flip = np.einsum("ij,ij->i", normals, wanted) < 0
    faces[flip] = faces[flip][:, ::-1]
    return vertices, faces


def _join(patches, scale=1.0):
    vertices, faces, offset = [], [], 0
    for v, f in patches:
        vertices.append(scale * v)
        faces.append(f + offset)
        offset += len(v)
    return cpt.Mesh(np.concatenate(vertices), np.concatenate(faces), auto_check=False)


def _quarter_symmetric(quarter):
    """Quarter x <= 0, y <= 0 -> full mesh with the yOz and xOz reflection symmetries (capytaine's nesting)."""
    return ReflectionSymmetricMesh(ReflectionSymmetricMesh(quarter, plane="yOz"), plane="xOz")


def resolution(shape, params, nu, refine=1.0, fine=False):
    """Panel sizes (h across, hx along x, h_lid or None for no lid) at this frequency, in units of a, and the
    node clustering. fine: square panels along x too, a lid as fine as the hull at every frequency."""
    res = RESOLUTION[shape]
    h = min(res["h"], 2.0 * np.pi / nu / res["per_wave"]) / refine
    length = params[0] if shape == "box" else 2.0 * params[0] if shape == "cylinder" else 2.0
    hx = h if fine else h * min(res["x_aspect"], max(1.0, 0.5 * length))
    lid = fine or nu > LID_FROM * first_irregular_nu(shape, params)
    return h, hx, ((1.0 if fine else res["lid_factor"]) * h if lid else None), res["blend"]


def first_irregular_nu(shape, params):
    """capytaine's estimate of the lowest irregular frequency (FloatingBody.first_irregular_frequency_estimate,
    the box formula applied to the waterline spans and the draft), as nu = omega^2 a / g."""
    if shape == "sphere":
        draft = 2.0 * params[0]
        span_x = span_y = 2.0 * np.sqrt(1.0 - (1.0 - draft) ** 2)
    elif shape == "box":
        span_x, span_y, draft = params[0], 1.0, params[1]
    else:
        draft = 2.0 * params[1]
        span_x, span_y = 2.0 * params[0], 2.0 * np.sqrt(1.0 - (1.0 - draft) ** 2)
    p = np.hypot(1.0 / span_x, 1.0 / span_y)
    return np.pi * p / np.tanh(np.pi * draft * p)


# ------------------------------------------------------------------------------------------------------ bodies

def sphere_body(fill, h, hx, h_lid, blend, scale=1.0):
    """Unit sphere (R = 1), draft 2 fill: the immersed spherical cap and its waterplane disk (lid); all lengths
    multiplied by scale."""
    R = 1.0
    draft = 2.0 * fill * R
    zc = R - draft
    theta_w = np.arccos(zc / R)                     # polar angle from the bottom to the waterline
    n_prof = _count(theta_w * R, h, "b", blend, minimum=6)
    theta = _nodes(n_prof, 0.0, theta_w, "b", blend)
    profile = np.stack([R * np.sin(theta), 0.0 * theta, zc - R * np.cos(theta)], axis=1)
    profile[-1, 2] = 0.0
    a = profile[-1, 0]                              # waterline radius
    r_max = R if zc < 0.0 else a
    n_rot = max(16, 2 * int(np.ceil(np.pi * r_max / h)))
    hull = RotationSymmetricMesh.from_profile_points(scale * profile, n=n_rot)
    if h_lid is None:
        return hull, None
    r = _nodes(_count(a, h_lid, "b", blend, minimum=3), 0.0, a, "b", blend)
    lid = RotationSymmetricMesh.from_profile_points(scale * np.stack([r, 0.0 * r, 0.0 * r], axis=1), n=n_rot)
    return hull, lid


def _grid(u, v, f):
    uu, vv = np.meshgrid(u, v, indexing="ij")
    return f(uu, vv)


def _lid(x_half, y_half, hx, hy, blend, scale):
    x = _nodes(_count(x_half, hx, "a", blend, minimum=2), -x_half, 0.0, "a", blend)
    y = _nodes(_count(y_half, hy, "a", blend, minimum=2), -y_half, 0.0, "a", blend)
    lid = _patch(_grid(x, y, lambda u, v: np.stack([u, v, 0 * u], -1)), lambda c: np.array([[0, 0, -1.0]]))
    return _quarter_symmetric(_join([lid], scale))


def box_body(lb, tb, h, hx, h_lid, blend, scale=1.0):
    """Box L = lb, B = 1, draft T = tb: bottom and four sides below z = 0, lid on z = 0; lengths x scale."""
    L, B, T = lb, 1.0, tb
    x = _nodes(_count(L / 2, hx, "a", blend, minimum=2), -L / 2, 0.0, "a", blend)
    y = _nodes(_count(B / 2, h, "a", blend, minimum=2), -B / 2, 0.0, "a", blend)
    z = _nodes(_count(T, h, "both", blend, minimum=2), -T, 0.0, "both", blend)
    bottom = _patch(_grid(x, y, lambda u, v: np.stack([u, v, -T + 0 * u], -1)), lambda c: np.array([[0, 0, -1.0]]))
    end = _patch(_grid(y, z, lambda u, v: np.stack([-L / 2 + 0 * u, u, v], -1)), lambda c: np.array([[-1.0, 0, 0]]))
    side = _patch(_grid(x, z, lambda u, v: np.stack([u, -B / 2 + 0 * u, v], -1)), lambda c: np.array([[0, -1.0, 0]]))
    hull = _quarter_symmetric(_join([bottom, end, side], scale))
    if h_lid is None:
        return hull, None
    return hull, _lid(L / 2, B / 2, max(hx, h_lid), h_lid, blend, scale)


def cylinder_body(ld, fill, h, hx, h_lid, blend, scale=1.0):
    """Horizontal cylinder R = 1, length L = 2 ld, axis along x at z = 1 - 2 fill: the wetted part of its curved
    surface and of its two end disks, and the lid on z = 0; lengths x scale."""
    R, L = 1.0, 2.0 * ld
    draft = 2.0 * fill * R
    zc = R - draft
    theta_w = np.arccos(zc / R)                     # half-angle of the wetted arc, from the bottom
    a = R * np.sin(theta_w)                         # half-breadth at the waterline
    x = _nodes(_count(L / 2, hx, "a", blend, minimum=2), -L / 2, 0.0, "a", blend)
    n_arc = _count(theta_w * R, h, "a", blend, minimum=4)
    n_arc += n_arc % 2
    theta = _nodes(n_arc, -theta_w, 0.0, "a", blend)       # y = R sin(theta) <= 0, clustered at the waterline
    xx, tt = np.meshgrid(x, theta, indexing="ij")
    curved = _patch(np.stack([xx, R * np.sin(tt), zc - R * np.cos(tt)], -1),
                    lambda c: np.stack([0 * c[:, 0], c[:, 1], c[:, 2] - zc], -1))

    # End disk segment at x = -L/2 (quarter y <= 0): Coons patch between the arc (bottom -> mid -> waterline),
    # the waterline (origin -> waterline point) and the symmetry line (bottom -> origin).
    m = max(2, n_arc // 2)
    u = np.linspace(0.0, 1.0, m + 1)

    def arc(th):
        return np.stack([R * np.sin(th), zc - R * np.cos(th)], -1)

    pb, pm, pw, po = arc(0.0), arc(-theta_w / 2), arc(-theta_w), np.array([0.0, 0.0])
    s_v0 = arc(-u * theta_w / 2)                    # bottom -> mid (v = 0)
    s_u1 = arc(-theta_w / 2 - u * theta_w / 2)      # mid -> waterline (u = 1)
    s_v1 = po + u[:, None] * (pw - po)              # origin -> waterline (v = 1)
    s_u0 = pb + u[:, None] * (po - pb)              # bottom -> origin (u = 0)
    U, V = np.meshgrid(u, u, indexing="ij")
    U3, V3 = U[..., None], V[..., None]
    yz = ((1 - V3) * s_v0[:, None] + V3 * s_v1[:, None] + (1 - U3) * s_u0[None, :] + U3 * s_u1[None, :]
          - ((1 - U3) * (1 - V3) * pb + U3 * (1 - V3) * pm + (1 - U3) * V3 * po + U3 * V3 * pw))
    cap = _patch(np.concatenate([np.full(U3.shape, -L / 2), yz], -1), lambda c: np.array([[-1.0, 0, 0]]))
    hull = _quarter_symmetric(_join([curved, cap], scale))
    if h_lid is None:
        return hull, None
    return hull, _lid(L / 2, a, max(hx, h_lid), h_lid, blend, scale)


BODIES = {"sphere": sphere_body, "box": box_body, "cylinder": cylinder_body}


# ------------------------------------------------------------------------------------------------------ solving

def _body(hull, lid, rotation_center=(0.0, 0.0, 0.0)):
    return cpt.FloatingBody(mesh=hull, lid_mesh=lid, dofs=cpt.rigid_body_dofs(rotation_center=rotation_center))


def solve(body, omega, g=G, rho=RHO):
    """5 x 5 added mass and damping (SI for the mesh's units) about the body's rotation centre, deep water."""
    A, B = np.zeros((5, 5)), np.zeros((5, 5))
    for j, dof in enumerate(DOFS):
        problem = cpt.RadiationProblem(body=body, radiating_dof=dof, omega=omega, water_depth=np.inf, rho=rho, g=g)
        result = _solver().solve(problem, keep_details=False, _check_wavelength=False)
        for i, other in enumerate(DOFS):
            A[i, j] = result.added_mass[other]
            B[i, j] = result.radiation_damping[other]
    return A, B


def dimensionless(shape, params, nus, refine=1.0):
    """(A, B) / (rho a^k) and / (rho omega a^k) at each nu, a = 1 (the meshes are built in units of the scale
    length), and the panel count (hull and lid) of each mesh. One body per distinct panel size."""
    nus = np.atleast_1d(nus)
    A = np.zeros((len(nus), 5, 5))
    B = np.zeros_like(A)
    panels = np.zeros(len(nus), dtype=np.int64)
    bodies = {}
    mask = _two_plane_mask()
    for k, nu in enumerate(nus):
        res = resolution(shape, params, nu, refine)
        if res not in bodies:
            bodies.clear()
            # capytaine 3.0.0 memoises NestedBlockCirculantMatrix.to_BlockCirculantMatrix (lru_cache, 128 entries
            # keyed by the matrix), which keeps every body's influence matrices alive: 12 GB over the table.
            NestedBlockCirculantMatrix.to_BlockCirculantMatrix.cache_clear()
            hull, lid = BODIES[shape](*params, *res)
            bodies[res] = (_body(hull, lid), hull.nb_faces + (lid.nb_faces if lid is not None else 0))
        body, panels[k] = bodies[res]
        omega = np.sqrt(nu * G)                      # a = 1: nu = omega^2 a / g
        a, b = solve(body, omega)
        a, b = 0.5 * (a + a.T), 0.5 * (b + b.T)      # reciprocity; removes round-off asymmetry
        A[k], B[k] = mask * a / RHO, mask * b / (RHO * omega)
    return A, B, panels


def coefficients(shape, params, nus, refine=1.0):
    """The table's values: dimensionless(), Richardson-extrapolated from the mesh twice as coarse where
    RESOLUTION says so (2 A(h) - A(2h): the sphere converges as O(h), measured)."""
    A, B, panels = dimensionless(shape, params, nus, refine)
    if RESOLUTION[shape].get("richardson"):
        A2, B2, _ = dimensionless(shape, params, nus, 0.5 * refine)
        A, B = 2.0 * A - A2, 2.0 * B - B2
    return A, B, panels


def _two_plane_mask():
    """Entries allowed by the xOz and yOz symmetries: the diagonal, surge-pitch and sway-roll."""
    m = np.eye(5)
    m[0, 4] = m[4, 0] = m[1, 3] = m[3, 1] = 1.0
    return m


# ------------------------------------------------------------------------------------------------------- table

def _axes(shape):
    if shape == "sphere":
        return [SPHERE_FILL], SPHERE_NU
    if shape == "box":
        return [BOX_LB, BOX_TB], BOX_NU
    return [CYL_LD, CYL_FILL], CYL_NU


def table(shape, refine=1.0, log=print):
    axes, nus = _axes(shape)
    shape_p = tuple(len(a) for a in axes)
    A = np.zeros(shape_p + (len(nus), 5, 5))
    B = np.zeros_like(A)
    panels = np.zeros(shape_p + (len(nus),), dtype=np.int64)
    t0 = time.time()
    for index in np.ndindex(*shape_p):
        params = [float(axis[k]) for axis, k in zip(axes, index)]
        A[index], B[index], panels[index] = coefficients(shape, params, nus, refine)
        log(f"{shape} {params} panels {panels[index].min()}..{panels[index].max()} ({time.time() - t0:.0f} s)")
    return axes, nus, A, B, panels


PARAM_NAMES = {"sphere": ("fill",), "box": ("lb", "tb"), "cylinder": ("ld", "fill")}


def main_table(out=OUT, shapes=("sphere", "box", "cylinder")):
    import os
    t_start = time.time()
    data, notes = {}, []
    for shape in shapes:
        t0 = time.time()
        axes, nus, A, B, panels = table(shape, log=lambda m: print(m, flush=True))
        for name, axis in zip(PARAM_NAMES[shape], axes):
            data[f"{shape}_{name}"] = axis.astype(np.float64)
        data[f"{shape}_nu"] = nus.astype(np.float64)
        data[f"{shape}_added_mass"] = A.astype(np.float32)
        data[f"{shape}_damping"] = B.astype(np.float32)
        r = RESOLUTION[shape]
        notes.append(f"{shape}: panel edge <= min({r['h']} a, wavelength/{r['per_wave']}) (x: up to "
                     f"{r['x_aspect']}x longer on long bodies), lid panels {r['lid_factor']}x, cosine clustering "
                     f"{r['blend']}, {panels.min()}..{panels.max()} panels incl. lid, {time.time() - t0:.0f} s")
    data["dofs"] = np.array(",".join(d.lower() for d in DOFS))
    meta = (f"capytaine {cpt.__version__} (Delhommeau Green function, deep water, rho {RHO}, g {G}); "
            f"wetted-surface meshes, lid on z = 0 from nu > {LID_FROM} x the first irregular frequency estimate; "
            + "; ".join(notes) + f"; generated {datetime.date.today().isoformat()} by scripts/radiation_tables.py in "
            f"{time.time() - t_start:.0f} s (one core)")
    data["metadata"] = np.array(meta)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    np.savez_compressed(out, **data)
    print(meta)
    print(f"wrote {out} ({os.path.getsize(out)} bytes)")


# ------------------------------------------------------------------------------------------------ references

def direct(shape, size, draft, omega, z_g=0.0, refine=2.0):
    """5 x 5 SI added mass and damping of a real-size body about (0, 0, z_g), straight from capytaine on the
    reference mesh (refine x finer than the table's, square panels, full lid). size as in
    water_sim.surfaces.radiation: sphere (R,), box (L, B, lz) with L >= B, cylinder (R, L)."""
    if shape == "sphere":
        a = size[0]
        params = [draft / (2 * a)]
    elif shape == "box":
        a = size[1]
        params = [size[0] / a, draft / a]
    else:
        a = size[0]
        params = [size[1] / (2 * a), draft / (2 * a)]
    nu = omega ** 2 * a / G
    NestedBlockCirculantMatrix.to_BlockCirculantMatrix.cache_clear()   # see dimensionless()
    hull, lid = BODIES[shape](*params, *resolution(shape, params, nu, refine, fine=True), scale=a)
    A, B = solve(_body(hull, lid, rotation_center=(0.0, 0.0, z_g)), omega)
    return 0.5 * (A + A.T), 0.5 * (B + B.T), hull.nb_faces + lid.nb_faces


def fixed_point(shape, size, draft, z_g, dof, inertia, stiffness, refine=2.0, rtol=1e-5):
    """omega = sqrt(C / (M + A_dof(omega))) with capytaine's A at every iterate; returns omega, A, B, panels."""
    omega = np.sqrt(stiffness / inertia)
    for _ in range(50):
        A, B, panels = direct(shape, size, draft, omega, z_g, refine)
        new = np.sqrt(stiffness / (inertia + A[dof, dof]))
        if abs(new - omega) < rtol * new:
            return new, A, B, panels
        omega = new
    raise RuntimeError("no convergence")


REF_CASES = {
    # name: shape, size, draft, z_G (body's centre above the waterline), omegas (rad/s)
    "sphere_0.5": ("sphere", (0.5,), 0.5, 0.0, (2.0, 3.5, 5.0)),
    "sphere_0.8": ("sphere", (0.8,), 0.8, 0.0, (2.0, 3.5, 5.0)),
    "sphere_1.2": ("sphere", (1.2,), 1.2, 0.0, (2.0, 3.5, 5.0)),
    "box_8x3x1.5": ("box", (8.0, 3.0, 1.5), 0.6, 0.15, (1.0, 2.0, 3.0, 4.5)),
    "cylinder_0.4x3": ("cylinder", (0.4, 3.0), 0.5, -0.1, (2.0, 4.0, 6.0)),
}


def main_reference():
    """The test constants (test/test_radiation.py) and the natural periods for the integration tests."""
    t0 = time.time()
    print(f"# capytaine {cpt.__version__}, deep water, rho {RHO}, g {G}; reference meshes (refine 2), "
          "5 x 5 about (0, 0, z_G)")
    for name, (shape, size, draft, z_g, omegas) in REF_CASES.items():
        for omega in omegas:
            A, B, panels = direct(shape, size, draft, omega, z_g)
            print(f"{name} omega {omega} panels {panels}")
            print("  A", np.array2string(A, precision=6, separator=", ", max_line_width=200).replace("\n", ""))
            print("  B", np.array2string(B, precision=6, separator=", ", max_line_width=200).replace("\n", ""))
    # Transfer check: about O, then moved to G by T^T A T, against the direct solve about G.
    shape, size, draft, z_g, omegas = REF_CASES["box_8x3x1.5"]
    for omega in omegas[:2]:
        A_o, B_o, _ = direct(shape, size, draft, omega, 0.0)
        A_g, B_g, _ = direct(shape, size, draft, omega, z_g)
        T = np.eye(5)
        T[0, 4], T[1, 3] = -z_g, z_g
        for name, M_o, M_g in (("A", A_o, A_g), ("B", B_o, B_g)):
            moved = T.T @ M_o @ T
            for i, j in ((3, 3), (4, 4), (1, 3), (0, 4)):
                print(f"transfer omega {omega} {name}{i + 1}{j + 1}: about O {M_o[i, j]:.6g}, moved {moved[i, j]:.6g}, "
                      f"direct about G {M_g[i, j]:.6g} ({moved[i, j] / M_g[i, j] - 1:+.2e})")
            print(f"   brief's form {name}44 = {name}44_O - 2 z {name}24_O + z^2 {name}22_O = "
                  f"{M_o[3, 3] - 2 * z_g * M_o[1, 3] + z_g ** 2 * M_o[1, 1]:.6g}")

    print("# natural periods (fixed points with capytaine at every iterate)")
    for R in (0.5, 0.8, 1.2):
        m = 500.0 * 4.0 / 3.0 * np.pi * R ** 3
        C = RHO * G * np.pi * R ** 2
        w, A, B, panels = fixed_point("sphere", (R,), R, 0.0, 2, m, C)
        zeta = B[2, 2] / (2.0 * np.sqrt(C * (m + A[2, 2])))
        print(f"sphere R {R}: m {m:.3f} kg, C33 {C:.2f} N/m, omega_n {w:.5f} rad/s, T3 {2 * np.pi / w:.5f} s, "
              f"A33 {A[2, 2]:.4f} kg, B33 {B[2, 2]:.4f} kg/s, zeta3 {zeta:.5f} (panels {panels})")
    L, Bw, H, T = 8.0, 3.0, 1.5, 0.6
    m = 400.0 * L * Bw * H
    V = L * Bw * T
    z_g = H / 2 - T
    C3 = RHO * G * L * Bw
    w, A, B, panels = fixed_point("box", (L, Bw, H), T, z_g, 2, m, C3)
    zeta = B[2, 2] / (2.0 * np.sqrt(C3 * (m + A[2, 2])))
    print(f"box 8x3x1.5 rho 400: m {m:.1f} kg, C33 {C3:.1f} N/m, omega_n {w:.5f} rad/s, T3 {2 * np.pi / w:.5f} s, "
          f"A33 {A[2, 2]:.2f} kg, B33 {B[2, 2]:.2f} kg/s, zeta3 {zeta:.5f} (panels {panels})")
    KB, KG = T / 2, H / 2
    for dof, name, I_wp, I_body in ((3, "roll", L * Bw ** 3 / 12, m * (Bw ** 2 + H ** 2) / 12),
                                     (4, "pitch", Bw * L ** 3 / 12, m * (L ** 2 + H ** 2) / 12)):
        GM = KB + I_wp / V - KG
        C = RHO * G * V * GM
        w, A, B, panels = fixed_point("box", (L, Bw, H), T, z_g, dof, I_body, C)
        zeta = B[dof, dof] / (2.0 * np.sqrt(C * (I_body + A[dof, dof])))
        print(f"box {name} about G (z_G {z_g} m): GM {GM:.5f} m, I {I_body:.1f} kg m^2, C {C:.1f} N m/rad, "
              f"omega_n {w:.5f} rad/s, T {2 * np.pi / w:.5f} s, A {A[dof, dof]:.2f} kg m^2, "
              f"B {B[dof, dof]:.2f} kg m^2/s, zeta {zeta:.5f} (panels {panels})")
    print(f"# {time.time() - t0:.0f} s")


CONVERGENCE_CASES = [
    ("sphere", [0.5], [0.1, 0.5, 1.0, 2.0, 5.0]),
    ("sphere", [0.15], [0.2, 1.0, 4.0]),
    ("box", [3.0, 0.5], [0.3, 1.0, 3.0, 6.0]),
    ("box", [8.0, 1.5], [0.3, 1.0, 3.0]),
    ("box", [1.0, 0.05], [0.3, 1.5, 6.0]),
    ("cylinder", [3.0, 0.3], [0.3, 1.0, 3.0]),
    ("cylinder", [8.0, 0.7], [0.3, 1.0, 3.0]),
]


def main_convergence():
    """Table resolution against a 2x finer mesh (Richardson pairs for the sphere): the largest difference per
    entry, scaled by sqrt(max_nu |X_ii| max_nu |X_jj|) over the case's frequencies (so small entries near a
    zero crossing are measured against their dof's scale)."""
    entries = [(0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (0, 4), (1, 3)]
    names = ["11", "22", "33", "44", "55", "15", "24"]
    for shape, params, nus in CONVERGENCE_CASES:
        t0 = time.time()
        A1, B1, n1 = coefficients(shape, params, nus, 1.0)
        A2, B2, n2 = coefficients(shape, params, nus, 2.0)
        out = []
        for label, X1, X2 in (("A", A1, A2), ("B", B1, B2)):
            d = np.sqrt(np.max(np.abs(np.einsum("kii->ki", X2)), axis=0))
            floor = 1e-3 * d.max()
            d = np.maximum(d, floor)
            err = np.max(np.abs(X1 - X2), axis=0) / np.outer(d, d)
            out.append(f"{label}: " + " ".join(f"{n} {err[i, j]:.3f}" for n, (i, j) in zip(names, entries)))
        print(f"{shape} {params} nu {nus} panels {n1.max()} vs {n2.max()} ({time.time() - t0:.0f} s)")
        for line in out:
            print("   ", line, flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=OUT)
    parser.add_argument("--shapes", default="sphere,box,cylinder")
    parser.add_argument("--reference", action="store_true", help="print the tests' reference values")
    parser.add_argument("--convergence", action="store_true", help="compare with a 2x finer mesh")
    args = parser.parse_args()
    cpt.set_logging("ERROR")
    if args.reference:
        main_reference()
    elif args.convergence:
        main_convergence()
    else:
        main_table(args.out, tuple(args.shapes.split(",")))
    sys.exit(0)

"""Frequency-domain radiation coefficients of floating bodies: added mass and radiation damping of a sphere, a box
and a horizontal circular cylinder at one frequency, interpolated from a linear potential-flow (BEM) table.

The table (``data/radiation_coefficients.npz``) was computed offline with capytaine 3.0.0 by
``scripts/radiation_tables.py`` (deep water, rho = 1000 kg/m^3, g = 9.81 m/s^2): for each shape family the 5 x 5
matrices A_ij, B_ij (surge, sway, heave, roll, pitch; rotations about the waterplane centre O) as functions of
the wetted shape and of nu = omega^2 a / g, dimensionless by rho a^(3 + r_i + r_j) (damping also by omega), a the
scale length (R for the sphere and the cylinder, the shorter horizontal edge B for the box) and r = 1 for a
rotation. docs/references.md, section Radiation coefficients, gives the method, the ranges and the measured
accuracy.

Conventions (those of capytaine): body axes x, y, z (z up), O = (0, 0, 0) the centre of the waterplane,
translations along the axes and small rotations about them (right-handed), so a unit rotation theta about a
centre c moves a point x by theta x (x - c). The coefficients are moved from O to the centre of gravity
G = (0, 0, z_G) by A_G = T^T A_O T with T = [[I, [r_G]x], [0, I]] (the motion about G written as a motion about
O), which gives A44_G = A44_O + 2 z_G A24_O + z_G^2 A22_O and A55_G = A55_O - 2 z_G A15_O + z_G^2 A11_O.

Interpolation: multilinear in (shape parameters, log nu) -- log in L/B, T/B and L/(2R), linear in the fills.
What is interpolated is not the table's A_O itself but the coefficients about a point P that moves with the
shape (the sphere's centre, the cylinder's axis, the box's mid-draft z = -T/2: exact transfers, undone after the
interpolation), where the rotational entries are small and smooth (about the sphere's centre they vanish, about
the cylinder's axis the roll ones do; about O they carry z^2 A22-like terms that grow as T^4), divided by their
leading powers of the body's length, (L/B)^(p_i + p_j) with p = (0, 1/2, 1/2, 1/2, 3/2) (strip theory: the sway,
heave and roll loads grow with the length, the pitch ones with its cube) and for the box (T/B)^(q_i + q_j) with
q = (1, 1, 0, 0, 0) (the horizontal added masses grow as the draft squared). Outside the table's range the
parameters are clamped to its edge in that normalised coefficient (the powers of the length and draft and the
point P still follow the body), and nu is clamped to [nu_min, nu_max]: below the range the coefficients keep
their low-frequency values (the damping still proportional to omega), above it the high-frequency ones (so the
damping of very short waves is overestimated: it tends to 0 there).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

from water_sim.constants import GRAVITY, WATER_DENSITY

TABLE = ("water_sim.surfaces", "data/radiation_coefficients.npz")   # package data (setup.py package_data)

SHAPES = ("sphere", "box", "cylinder")
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")

_ROTATION = np.array([0, 0, 0, 1, 1])                    # the table's five dofs: 1 for a rotation
_LENGTH_POWER = np.array([0.0, 0.5, 0.5, 0.5, 1.5])      # p_i: leading power of L/B (L/2R)
_DRAFT_POWER = np.array([1.0, 1.0, 0.0, 0.0, 0.0])       # q_i: leading power of T/B (box)
_PARAMS = {"sphere": ("fill",), "box": ("lb", "tb"), "cylinder": ("ld", "fill")}
_LOG_AXIS = {"fill": False, "lb": True, "tb": True, "ld": True}


@dataclass(frozen=True)
class RadiationCoefficients:
    """Added mass and radiation damping at one frequency, SI, about the body's centre G in body axes (x along the
    body's first edge / the cylinder's axis). Rows and columns: surge, sway, heave, roll, pitch, yaw (yaw's are
    0: not tabulated). Units: kg, kg m (couplings), kg m^2 (moments); damping the same per second."""

    omega: float
    added_mass: np.ndarray
    damping: np.ndarray

    def __post_init__(self):
        for name in ("added_mass", "damping"):
            value = np.array(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class _Family:
    params: tuple          # the table's shape-parameter axes, ascending
    axes: tuple            # their interpolation coordinates (log or linear)
    log_nu: np.ndarray
    added_mass: np.ndarray  # about P, normalised: shape axes + (n_nu, 5, 5)
    damping: np.ndarray


@functools.lru_cache(maxsize=1)
def _table():
    """The table, read once (on the first call that needs it) and kept."""
    source = resources.files(TABLE[0]).joinpath(TABLE[1])
    if not source.is_file():
        raise FileNotFoundError(f"radiation table {TABLE[1]} of {TABLE[0]} is missing (scripts/radiation_tables.py "
                                "makes it)")
    families = {}
    with source.open("rb") as stream, np.load(stream) as data:
        metadata = str(data["metadata"])
        for shape in SHAPES:
            raw = [np.asarray(data[f"{shape}_{name}"], dtype=float) for name in _PARAMS[shape]]
            nu = np.asarray(data[f"{shape}_nu"], dtype=float)
            A = np.asarray(data[f"{shape}_added_mass"], dtype=float)
            B = np.asarray(data[f"{shape}_damping"], dtype=float)
            expected = tuple(len(a) for a in raw) + (len(nu), 5, 5)
            if A.shape != expected or B.shape != expected:
                raise ValueError(f"radiation table {TABLE[1]}: {shape} arrays {A.shape}, {B.shape}, "
                                 f"expected {expected}")
            # Every node moved to its own point P and normalised by its own powers (both undone at the query).
            grids = np.meshgrid(*raw, indexing="ij")
            scale = _scale(shape, *grids)[..., None, :, :]
            T = _transfer(_pivot(shape, *grids)[..., None] * np.ones(len(nu)), 5)
            Tt = np.swapaxes(T, -1, -2)
            A, B = Tt @ A @ T / scale, Tt @ B @ T / scale
            # Exact zeros of potential flow about P, where the table only holds the BEM's residue (< 1e-3 of the
            # translational entries): a rotation about the sphere's centre moves no water (every normal passes
            # through it), nor does a roll about the cylinder's axis (radial normals on the curved surface, the
            # end disks slide in their own planes).
            rotations = [3, 4] if shape == "sphere" else [3] if shape == "cylinder" else []
            for M in (A, B):
                M[..., rotations, :] = 0.0
                M[..., :, rotations] = 0.0
            axes = tuple(np.log(a) if _LOG_AXIS[n] else a for a, n in zip(raw, _PARAMS[shape]))
            families[shape] = _Family(tuple(raw), axes, np.log(nu), A, B)
    return families, metadata


def table_metadata() -> str:
    """The table's provenance (capytaine version, mesh resolutions, date)."""
    return _table()[1]


def table_ranges() -> dict:
    """{shape: {parameter: (low, high)}} of the table, with 'nu' = omega^2 a / g."""
    out = {}
    for shape, family in _table()[0].items():
        ranges = {}
        for name, axis in zip(_PARAMS[shape], family.params):
            ranges[name] = (float(axis[0]), float(axis[-1]))
        ranges["nu"] = tuple(float(v) for v in np.exp(family.log_nu[[0, -1]]))
        out[shape] = ranges
    return out


def _pivot(shape, *params):
    """Height of the interpolation point P above O, in units of a: the sphere's centre, the cylinder's axis
    (1 - 2 fill), the box's mid-draft (-T/2B)."""
    if shape == "box":
        return -0.5 * np.asarray(params[1], dtype=float)
    return 1.0 - 2.0 * np.asarray(params[-1], dtype=float)


def _transfer(z, n=6):
    """T (n x n, n = 5 or 6, per z): the motion about (0, 0, z) written as a motion about O, so that coefficients
    about O become T^T A T about (0, 0, z). r x theta with r = (0, 0, z): roll -> + z sway, pitch -> - z surge."""
    z = np.asarray(z, dtype=float)
    T = np.broadcast_to(np.eye(n), z.shape + (n, n)).copy()
    T[..., 0, 4] = -z
    T[..., 1, 3] = z
    return T


def _scale(shape, *params):
    """The normalisation (L/B)^(p_i + p_j) (T/B)^(q_i + q_j) (5 x 5 per parameter point; 1 for the sphere)."""
    shape_out = np.shape(params[0]) + (5, 5)
    if shape == "sphere":
        return np.ones(shape_out)
    length = np.asarray(params[0], dtype=float)[..., None, None]
    p = _LENGTH_POWER[:, None] + _LENGTH_POWER[None, :]
    s = length ** p
    if shape == "box":
        s = s * np.asarray(params[1], dtype=float)[..., None, None] ** (_DRAFT_POWER[:, None] + _DRAFT_POWER[None, :])
    return np.broadcast_to(s, shape_out)


def _bracket(axis, x):
    """Index i and weight t of x in the ascending axis (clamped to its ends): x = (1 - t) axis[i] + t axis[i+1]."""
    x = min(max(x, axis[0]), axis[-1])
    i = int(np.clip(np.searchsorted(axis, x, side="right") - 1, 0, len(axis) - 2))
    return i, (x - axis[i]) / (axis[i + 1] - axis[i])


def _interpolate(family, coords, log_nu):
    brackets = [_bracket(axis, x) for axis, x in zip(family.axes, coords)] + [_bracket(family.log_nu, log_nu)]
    A = np.zeros((5, 5))
    B = np.zeros((5, 5))
    for corner in np.ndindex(*(2,) * len(brackets)):
        weight = 1.0
        index = []
        for (i, t), c in zip(brackets, corner):
            weight *= t if c else 1.0 - t
            index.append(i + c)
        if weight == 0.0:
            continue
        A += weight * family.added_mass[tuple(index)]
        B += weight * family.damping[tuple(index)]
    return A, B


def _finite_positive(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


def _geometry(shape, size, draft):
    """(scale length a, table parameters, swap x/y, height) after checking the inputs."""
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}: expected one of {', '.join(SHAPES)}")
    n_size = {"sphere": 1, "box": 3, "cylinder": 2}[shape]
    size = np.atleast_1d(np.asarray(size, dtype=object)).ravel()
    if len(size) != n_size:
        expected = {"sphere": "(R,)", "box": "(lx, ly, lz)", "cylinder": "(R, L)"}[shape]
        raise ValueError(f"{shape} size must be {expected}, got {len(size)} value(s)")
    size = [_finite_positive(f"{shape} size[{k}]", v) for k, v in enumerate(size)]
    try:
        draft = float(draft)
    except (TypeError, ValueError):
        raise ValueError(f"draft must be a number, got {draft!r}") from None
    height = {"sphere": lambda: 2.0 * size[0], "box": lambda: size[2], "cylinder": lambda: 2.0 * size[0]}[shape]()
    if not math.isfinite(draft) or not 0.0 < draft < height:
        raise ValueError(f"draft must lie in (0, {height:g}) m for this {shape} (its height), got {draft!r}: the "
                         "body must be floating, neither out of the water nor submerged")
    swap = False
    if shape == "sphere":
        a = size[0]
        params = (draft / (2.0 * a),)
    elif shape == "box":
        lx, ly, _ = size
        swap = ly > lx
        length, a = (ly, lx) if swap else (lx, ly)
        params = (length / a, draft / a)
    else:
        a, length = size
        params = (length / (2.0 * a), draft / (2.0 * a))
    return a, params, swap


def _to_six(M5):
    M = np.zeros((6, 6))
    M[:5, :5] = M5
    return M


# Table axes (x along the long edge) -> body axes when the box's y edge is the longer: a rotation of +90 degrees
# about z, x_table = y_body, y_table = -x_body, applied to the translations and to the rotations alike.
_SWAP = np.zeros((6, 6))
_SWAP[0, 1] = _SWAP[3, 4] = 1.0
_SWAP[1, 0] = _SWAP[4, 3] = -1.0
_SWAP[2, 2] = _SWAP[5, 5] = 1.0


def radiation_coefficients(shape: str, size, draft: float, omega: float,
                           centre_height: float) -> RadiationCoefficients:
    """Added mass and radiation damping of a floating body at angular frequency omega (rad/s), deep water.

    shape: "sphere", "box" or "cylinder". size: sphere (R,), box (lx, ly, lz) full edges, cylinder (R, L) with its
    axis along body x. draft: depth of the lowest point below the waterline, 0 < draft < height (2R, lz, 2R).
    centre_height: height z_G of the centre of gravity above the waterline (negative below it); the rotational
    coefficients are about G. Raises ValueError for an unknown shape, a size or draft out of range, or a
    non-finite or non-positive omega."""
    a, params, swap = _geometry(shape, size, draft)
    omega = _finite_positive("omega", omega)
    try:
        z_g = float(centre_height)
    except (TypeError, ValueError):
        raise ValueError(f"centre_height must be a number, got {centre_height!r}") from None
    if not math.isfinite(z_g):
        raise ValueError(f"centre_height must be finite, got {centre_height!r}")
    family = _table()[0][shape]
    coords = [math.log(p) if _LOG_AXIS[n] else p for p, n in zip(params, _PARAMS[shape])]
    nu = omega * omega * a / GRAVITY
    A, B = _interpolate(family, coords, math.log(nu))
    scale = _scale(shape, *params)
    T = _transfer(z_g / a - float(_pivot(shape, *params)), 5)        # about P -> about G, in units of a
    dim = WATER_DENSITY * a ** (3 + _ROTATION[:, None] + _ROTATION[None, :])
    A = _to_six(T.T @ (A * scale) @ T * dim)
    B = _to_six(T.T @ (B * scale) @ T * dim * omega)
    if swap:      # G is on the z axis: the turn about z and the transfer commute
        A, B = _SWAP.T @ A @ _SWAP, _SWAP.T @ B @ _SWAP
    return RadiationCoefficients(omega, A, B)


def natural_frequency(shape: str, size, draft: float, centre_height: float, dof, mass_or_inertia: float,
                      stiffness: float, rtol: float = 1e-4, max_iter: int = 200):
    """Undamped natural frequency of one dof with its frequency-dependent added mass: the fixed point
    omega = sqrt(C / (M + A_dof(omega))), iterated from omega = sqrt(C / M) to a relative change < rtol.

    dof: "surge", "sway", "heave", "roll", "pitch" or its index 0..4; mass_or_inertia: M in kg (translation) or
    kg m^2 about G (rotation); stiffness: C in N/m or N m/rad. Returns (omega_n, RadiationCoefficients at omega_n).
    The added mass A(omega) only grows through the low-frequency range where it is tabulated, so the iteration
    contracts (|d ln(M + A) / d ln omega| < 2); it is relaxed if it oscillates."""
    if isinstance(dof, str):
        if dof.lower() not in DOF_NAMES[:5]:
            raise ValueError(f"unknown dof {dof!r}: expected one of {', '.join(DOF_NAMES[:5])}")
        k = DOF_NAMES.index(dof.lower())
    elif isinstance(dof, (int, np.integer)) and 0 <= int(dof) < 5:
        k = int(dof)
    else:
        raise ValueError(f"dof must be a name or an index 0..4, got {dof!r}")
    M = _finite_positive("mass_or_inertia", mass_or_inertia)
    C = _finite_positive("stiffness", stiffness)
    omega = math.sqrt(C / M)
    relax = 1.0
    previous_step = 0.0
    for _ in range(max_iter):
        coefficients = radiation_coefficients(shape, size, draft, omega, centre_height)
        total = M + coefficients.added_mass[k, k]
        if total <= 0.0:
            raise ValueError(f"mass_or_inertia + added mass is {total:g} <= 0 for dof {DOF_NAMES[k]}")
        target = math.sqrt(C / total)
        step = target - omega
        if previous_step * step < 0.0:       # oscillating: relax
            relax = max(0.1, 0.5 * relax)
        if abs(step) <= rtol * target:
            return target, radiation_coefficients(shape, size, draft, target, centre_height)
        omega, previous_step = omega + relax * step, step
    raise RuntimeError(f"natural frequency of {shape} {DOF_NAMES[k]} did not converge in {max_iter} iterations")

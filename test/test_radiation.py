"""Radiation coefficients (water_sim.surfaces.radiation) against Hulme's (1982) hemisphere, against capytaine run
directly on finer meshes at points between the table's nodes, the transfer to the centre of gravity, the box's
axis swap, the natural-frequency fixed point and the refusal of bad inputs. docs/references.md, section
Radiation coefficients."""
import math

import numpy as np
import pytest

from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.surfaces import radiation
from water_sim.surfaces.radiation import RadiationCoefficients, natural_frequency, radiation_coefficients

pytestmark = pytest.mark.unit

RHO, G = WATER_DENSITY, GRAVITY

# Hulme, A. (1982), "The wave forces acting on a floating hemisphere undergoing forced periodic oscillations",
# J. Fluid Mech. 121, 443-463, table 1 (heave): mu = A33 / (2/3 pi rho R^3) and lambda = B33 / (2/3 pi rho R^3
# omega) against KR = omega^2 R / g, deep water. Values as transcribed in MarineHydro.jl,
# test/consistency_with_analytical_solutions.jl (github.com/symbiotic-engineering/MarineHydro.jl), which cites
# doi:10.1017/S0022112082001980; a subset of its 25 rows.
HULME_HEAVE = {   # KR: (mu, lambda)
    0.05: (0.8764, 0.1036),
    0.1: (0.8627, 0.1816),
    0.2: (0.7938, 0.2793),
    0.3: (0.7157, 0.3254),
    0.5: (0.5861, 0.3391),
    0.7: (0.4999, 0.3098),
    1.0: (0.4284, 0.2484),
    1.4: (0.3924, 0.1756),
    2.0: (0.3884, 0.1031),
    3.0: (0.4111, 0.0452),
    5.0: (0.4471, 0.0116),
}


def test_hemisphere_heave_matches_hulme_1982():
    """A floating hemisphere (sphere at draft R, nu = KR). Tolerances: added mass 2% -- the table's sphere values
    are Richardson-extrapolated from meshes of 0.24 and 0.12 R, +0.8% off Hulme at KR = 1 before interpolation
    (docs), and the interpolation in log nu between its 30 frequencies adds < 0.5%: measured within 1.3% over
    these KR; damping 0.006 absolute, 2% of its peak 0.34 (measured within 0.0024; relative errors mean nothing
    where lambda -> 0 at high KR)."""
    R = 1.3
    scale = 2.0 / 3.0 * math.pi * RHO * R ** 3
    for kr, (mu, lam) in HULME_HEAVE.items():
        omega = math.sqrt(kr * G / R)
        c = radiation_coefficients("sphere", (R,), R, omega, 0.0)
        assert c.added_mass[2, 2] / scale == pytest.approx(mu, rel=0.02), kr
        assert c.damping[2, 2] / (scale * omega) == pytest.approx(lam, abs=0.006), kr


def _six(a5):
    out = np.zeros((6, 6))
    out[:5, :5] = a5
    return out


def test_coefficients_are_symmetric_dissipative_and_have_no_yaw():
    """Potential-flow reciprocity makes A and B symmetric; B is positive semi-definite (a body radiates energy,
    never absorbs it): for an axisymmetric body the surge-pitch block is exactly rank one (both radiate the same
    cos(theta) wave), so the BEM's round-off may leave an eigenvalue of -1e-5 max|B|, allowed up to -1e-3. Yaw is
    not tabulated (rows and columns 0); the arrays are read-only."""
    cases = [("sphere", (0.7,), 0.3), ("box", (5.0, 2.0, 1.0), 0.4), ("box", (2.0, 5.0, 1.0), 0.4),
             ("cylinder", (0.5, 4.0), 0.7)]
    for shape, size, draft in cases:
        for omega in (0.5, 2.0, 6.0):
            c = radiation_coefficients(shape, size, draft, omega, 0.2)
            assert isinstance(c, RadiationCoefficients) and c.omega == omega
            for m in (c.added_mass, c.damping):
                assert m.shape == (6, 6) and np.all(np.isfinite(m))
                np.testing.assert_allclose(m, m.T, atol=1e-9 * np.abs(m).max())
                assert not m[5].any() and not m[:, 5].any()
                assert not m.flags.writeable
            assert np.linalg.eigvalsh(c.damping[:5, :5]).min() > -1e-3 * np.abs(c.damping).max()
            assert np.all(np.diag(c.added_mass)[:5] > 0.0)


def test_transfer_to_the_centre_of_gravity():
    """Rotations about G = (0, 0, z_G) are rotations about O plus the translation r_G x theta, so A_G = T^T A_O T:
    A44_G = A44_O + 2 z_G A24_O + z_G^2 A22_O, A55_G = A55_O - 2 z_G A15_O + z_G^2 A11_O, A24_G = A24_O + z_G A22_O,
    A15_G = A15_O - z_G A11_O; translations unchanged. (The signs follow capytaine's right-handed rotation dofs;
    the direct capytaine solve about G in test_off_grid_values_match_capytaine_directly checks them.)"""
    size, draft, omega = (6.0, 2.5, 1.2), 0.5, 1.7
    o = radiation_coefficients("box", size, draft, omega, 0.0)
    for z in (0.35, -0.8):
        g = radiation_coefficients("box", size, draft, omega, z)
        for M_o, M_g in ((o.added_mass, g.added_mass), (o.damping, g.damping)):
            assert M_g[3, 3] == pytest.approx(M_o[3, 3] + 2 * z * M_o[1, 3] + z * z * M_o[1, 1], rel=1e-12)
            assert M_g[4, 4] == pytest.approx(M_o[4, 4] - 2 * z * M_o[0, 4] + z * z * M_o[0, 0], rel=1e-12)
            assert M_g[1, 3] == pytest.approx(M_o[1, 3] + z * M_o[1, 1], rel=1e-12)
            assert M_g[0, 4] == pytest.approx(M_o[0, 4] - z * M_o[0, 0], rel=1e-12)
            np.testing.assert_array_equal(M_g[:3, :3], M_o[:3, :3])


def test_box_with_the_long_edge_along_y_swaps_the_axes():
    """A box lx < ly is the table's box (long edge along x) turned 90 degrees about z: x_table = y, y_table = -x.
    Surge <-> sway and roll <-> pitch swap; the couplings change sign (sway-roll of the turned box is minus the
    table's surge-pitch: the rotation maps e_x -> -e_y for translations and rotations alike)."""
    along_x = radiation_coefficients("box", (7.0, 2.0, 1.2), 0.5, 1.5, 0.1)
    along_y = radiation_coefficients("box", (2.0, 7.0, 1.2), 0.5, 1.5, 0.1)
    for a, b in ((along_x.added_mass, along_y.added_mass), (along_x.damping, along_y.damping)):
        for i, j in ((0, 1), (1, 0), (2, 2), (3, 4), (4, 3)):
            assert b[i, i] == pytest.approx(a[j, j], rel=1e-12)
        assert b[0, 4] == pytest.approx(-a[1, 3], rel=1e-12)
        assert b[1, 3] == pytest.approx(-a[0, 4], rel=1e-12)
    square = radiation_coefficients("box", (3.0, 3.0, 1.0), 0.4, 2.0, 0.0).added_mass
    assert square[0, 0] == pytest.approx(square[1, 1], rel=1e-12)
    assert square[0, 4] == pytest.approx(-square[1, 3], rel=1e-12)


def test_outside_the_table_the_values_are_clamped_to_its_edge():
    """nu beyond the table's ends takes the edge values (A constant, B / omega constant); a fill beyond the sphere's
    range takes the edge fill's translational coefficients (the rotational ones still follow the body's own
    centre, radiation.py)."""
    ranges = radiation.table_ranges()
    R = 0.9
    nu_lo, nu_hi = ranges["sphere"]["nu"]
    w_lo, w_hi = math.sqrt(nu_lo * G / R), math.sqrt(nu_hi * G / R)
    for w_edge, w_out in ((w_lo, 0.3 * w_lo), (w_hi, 3.0 * w_hi)):
        edge = radiation_coefficients("sphere", (R,), R, w_edge, 0.0)
        out = radiation_coefficients("sphere", (R,), R, w_out, 0.0)
        np.testing.assert_allclose(out.added_mass, edge.added_mass, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.damping / w_out, edge.damping / w_edge, rtol=1e-12, atol=1e-12)
    fill_lo, fill_hi = ranges["sphere"]["fill"]
    edge = radiation_coefficients("sphere", (R,), 2 * R * fill_hi, 2.0, 0.0)
    out = radiation_coefficients("sphere", (R,), 2 * R * (fill_hi + 0.5 * (1 - fill_hi)), 2.0, 0.0)
    np.testing.assert_allclose(out.added_mass[:3, :3], edge.added_mass[:3, :3], rtol=1e-12)


@pytest.mark.parametrize("call, message", [
    (lambda: radiation_coefficients("cone", (1.0,), 0.5, 1.0, 0.0), "unknown shape 'cone'"),
    (lambda: radiation_coefficients("sphere", (1.0,), 0.0, 1.0, 0.0), "draft must lie in (0, 2)"),
    (lambda: radiation_coefficients("sphere", (1.0,), 2.0, 1.0, 0.0), "draft must lie in (0, 2)"),
    (lambda: radiation_coefficients("box", (2.0, 1.0, 0.5), 0.6, 1.0, 0.0), "draft must lie in (0, 0.5)"),
    (lambda: radiation_coefficients("box", (2.0, 1.0, 0.5), -0.1, 1.0, 0.0), "draft must lie in (0, 0.5)"),
    (lambda: radiation_coefficients("cylinder", (0.5, 3.0), float("nan"), 1.0, 0.0), "draft must lie in"),
    (lambda: radiation_coefficients("box", (2.0, 1.0, 0.5), 0.2, float("inf"), 0.0), "omega must be finite"),
    (lambda: radiation_coefficients("box", (2.0, 1.0, 0.5), 0.2, 0.0, 0.0), "omega must be finite and > 0"),
    (lambda: radiation_coefficients("box", (2.0, 1.0, 0.5), 0.2, 1.0, float("nan")), "centre_height must be"),
    (lambda: radiation_coefficients("box", (2.0, 1.0), 0.2, 1.0, 0.0), "box size must be (lx, ly, lz)"),
    (lambda: radiation_coefficients("box", (2.0, -1.0, 0.5), 0.2, 1.0, 0.0), "box size[1] must be finite"),
    (lambda: radiation_coefficients("cylinder", (0.5, float("inf")), 0.2, 1.0, 0.0), "cylinder size[1]"),
    (lambda: radiation_coefficients("sphere", ("a",), 0.2, 1.0, 0.0), "sphere size[0] must be a number"),
    (lambda: natural_frequency("box", (2.0, 1.0, 0.5), 0.2, 0.0, "yaw", 1.0, 1.0), "unknown dof 'yaw'"),
    (lambda: natural_frequency("box", (2.0, 1.0, 0.5), 0.2, 0.0, 7, 1.0, 1.0), "dof must be a name or"),
    (lambda: natural_frequency("box", (2.0, 1.0, 0.5), 0.2, 0.0, "heave", -1.0, 1.0), "mass_or_inertia must"),
    (lambda: natural_frequency("box", (2.0, 1.0, 0.5), 0.2, 0.0, "heave", 1.0, math.nan), "stiffness must"),
])
def test_bad_inputs_are_refused_with_a_clear_message(call, message):
    with pytest.raises(ValueError) as info:
        call()
    assert message in str(info.value)


def test_the_table_is_read_once_and_says_where_it_came_from():
    radiation.radiation_coefficients("sphere", (1.0,), 1.0, 2.0, 0.0)
    before = radiation._table.cache_info()
    radiation.radiation_coefficients("box", (3.0, 1.0, 1.0), 0.5, 2.0, 0.0)
    after = radiation._table.cache_info()
    assert after.misses == before.misses and after.currsize == 1
    assert "capytaine 3.0.0" in radiation.table_metadata()
    ranges = radiation.table_ranges()
    assert ranges["box"]["lb"] == (1.0, 8.0) and ranges["box"]["tb"] == (0.05, 1.5)
    assert ranges["cylinder"]["ld"] == (1.0, 10.0) and ranges["sphere"]["nu"] == pytest.approx((0.02, 8.0))


# capytaine 3.0.0 run directly (scripts/radiation_tables.py --reference: deep water, rho 1000, g 9.81, the
# script's meshes refined 2x against the table's -- panel edge <= 0.1 a, square panels along x too, a lid as
# fine as the hull at every frequency; sphere 5936 panels, box 1808, cylinder 7828 -- the 5 x 5 about
# (0, 0, z_G)). Entries (11, 22, 33, 44, 55, 15, 24) of A (kg, kg m, kg m^2) and B (per second) at each omega.
ENTRIES = ((0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (0, 4), (1, 3))
CAPYTAINE = {
    # name: (shape, size, draft, z_G, [(omega, A entries, B entries), ...])
    "sphere R 0.5": ("sphere", (0.5,), 0.5, 0.0, [
        (2.0, (146.71, 146.71, 208.81, 0, 0, 0, 0), (4.5899, 4.5899, 148.61, 0, 0, 0, 0)),
        (3.5, (175.01, 175.01, 139.55, 0, 0, 0, 0), (154.06, 154.06, 297.7, 0, 0, 0, 0)),
        (5.0, (120.05, 120.05, 105.74, 0, 0, 0, 0), (534.11, 534.11, 257.92, 0, 0, 0, 0))]),
    "sphere R 0.8": ("sphere", (0.8,), 0.8, 0.0, [
        (2.0, (645.37, 645.37, 753.08, 0, 0, 0, 0), (70.205, 70.205, 715.96, 0, 0, 0, 0)),
        (3.5, (622.43, 622.43, 464.72, 0, 0, 0, 0), (1341.7, 1341.7, 936.72, 0, 0, 0, 0)),
        (5.0, (265.21, 265.21, 422.47, 0, 0, 0, 0), (1817.3, 1817.3, 536.11, 0, 0, 0, 0))]),
    "sphere R 1.2": ("sphere", (1.2,), 1.2, 0.0, [
        (2.0, (2353.1, 2353.1, 2161.6, 0, 0, 0, 0), (688.88, 688.88, 2473.4, 0, 0, 0, 0)),
        (3.5, (1349.6, 1349.6, 1425.8, 0, 0, 0, 0), (5123.0, 5123.0, 2043.9, 0, 0, 0, 0)),
        (5.0, (632.32, 632.32, 1511.3, 0, 0, 0, 0), (3974.2, 3974.2, 786.43, 0, 0, 0, 0))]),
    # G at the box's centre, 0.15 m above the waterline (a uniform box of density 400 kg/m^3).
    "box 8 x 3 x 1.5": ("box", (8.0, 3.0, 1.5), 0.6, 0.15, [
        (1.0, (2439.0, 7680.6, 46073, 9119.3, 1.3489e5, 5779.3, -825.59),
         (59.507, 113.17, 16353, 30.087, 2978.9, 421.45, -58.402)),
        (2.0, (2623.0, 9589.4, 28166, 9003.7, 1.2572e5, 4703.5, -860.01),
         (2037.5, 8815.5, 33247, 1053.0, 66018, 11508, -3049.5)),
        (3.0, (2138.5, 3831.2, 23070, 8575.4, 96741, -332.1, 1051.5),
         (5796.4, 19941, 20601, 480.97, 70724, 11495, -3011.2)),
        (4.5, (347.35, 863.83, 25885, 8772.6, 98788, -683.77, 693.29),
         (6246.6, 17312, 4681.6, 354.46, 14316, 4783.9, 1665.9))]),
    # About the axis, 0.1 m below the waterline: roll about the axis moves no water (its entries are 0).
    "cylinder R 0.4 L 3": ("cylinder", (0.4, 3.0), 0.5, -0.1, [
        (2.0, (222.79, 1247.0, 978.59, 0, 466.43, 93.025, 0), (33.461, 132.26, 984.78, 0, 53.009, 42.128, 0)),
        (4.0, (182.84, 701.64, 487.06, 0, 368.72, -13.614, 0), (405.95, 4519.9, 1132.2, 0, 440.88, 363.19, 0)),
        (6.0, (93.276, 147.91, 551.58, 0, 323.87, -11.083, 0), (843.66, 3181.1, 247.7, 0, 125.28, 65.024, 0))]),
}


def _scaled_errors(name):
    """|table - capytaine| per entry, divided by sqrt(s_i s_j) with s_i the largest |X_ii| of the case over its
    frequencies (an entry is measured against the scale of its dofs, not against itself where it crosses 0)."""
    shape, size, draft, z_g, rows = CAPYTAINE[name]
    ref = {"A": np.array([r[1] for r in rows], float), "B": np.array([r[2] for r in rows], float)}
    got = {"A": [], "B": []}
    for omega, _, _ in rows:
        c = radiation_coefficients(shape, size, draft, omega, z_g)
        got["A"].append([c.added_mass[i, j] for i, j in ENTRIES])
        got["B"].append([c.damping[i, j] for i, j in ENTRIES])
    errors = {}
    for key in ("A", "B"):
        diag = np.abs(ref[key][:, :5]).max(axis=0)
        diag = np.maximum(diag, 1e-3 * diag.max())
        s = np.array([math.sqrt(diag[i] * diag[j]) for i, j in ENTRIES])
        errors[key] = np.abs(np.array(got[key]) - ref[key]) / s
    return errors


@pytest.mark.parametrize("name", list(CAPYTAINE))
def test_off_grid_values_match_capytaine_directly(name):
    """Between the table's nodes (L/B = 2.67 and T/B = 0.2 for the box, L/2R = 3.75 and fill 0.625 for the
    cylinder, nu off the frequency nodes for all), on G (the box and the cylinder about points off O, so the
    transfer is checked against capytaine's own rotation centre too). Errors are relative to the dofs' scales
    (_scaled_errors). Tolerances from the measured table-vs-2x-finer-mesh differences (docs/references.md,
    section Radiation coefficients) plus the interpolation: sphere 1.5% (Richardson-extrapolated table against a
    single fine mesh, measured <= 0.9%); box and cylinder added mass 5% (measured <= 4%), damping 8% at
    nu <= 3 (measured <= 6.9%: the roll and pitch damping are small entries) and 15% above (measured 13.7% at
    nu = 6.2, where the damping falls steeply and the table's 5 panels per wavelength resolve it least)."""
    shape, size, draft, z_g, rows = CAPYTAINE[name]
    errors = _scaled_errors(name)
    a = size[1] if shape == "box" else size[0]
    for k, (omega, _, _) in enumerate(rows):
        nu = omega * omega * a / G
        tol_a, tol_b = (0.015, 0.015) if shape == "sphere" else (0.05, 0.08 if nu <= 3.0 else 0.15)
        assert errors["A"][k].max() < tol_a, (omega, errors["A"][k])
        assert errors["B"][k].max() < tol_b, (omega, errors["B"][k])


# Heave natural frequencies: fixed points of omega^2 = rho g A_w / (m + A33(omega)) with capytaine's A33 at every
# iterate (scripts/radiation_tables.py --reference, the meshes above): spheres of density 500 kg/m^3 at draft R,
# the box 8 x 3 x 1.5 m of density 400 at draft 0.6 m. (omega_n rad/s, A33 kg, B33 kg/s at omega_n.)
NATURAL = {
    ("sphere", (0.5,), 0.5, 0.0): (4.54352, 111.4292, 284.0245),
    ("sphere", (1.2,), 1.2, 0.0): (2.93283, 1540.3967, 2534.4511),
    ("box", (8.0, 3.0, 1.5), 0.6, 0.15): (2.47879, 23917.92, 29195.85),
}


@pytest.mark.parametrize("case", list(NATURAL))
def test_heave_natural_frequency_is_the_fixed_point(case):
    """natural_frequency returns omega_n with omega_n^2 (m + A33(omega_n)) = C33 to 1e-4 and the coefficients at
    omega_n; against capytaine's own fixed point within 1% in omega_n (A33 within 4% of the table's accuracy
    above, and omega_n moves as (m + A33)^-1/2: a 4% error in A33 = 0.45 m shifts it by < 1%) and 10% in B33."""
    shape, size, draft, z_g = case
    if shape == "sphere":
        R = size[0]
        m, area = 500.0 * 4.0 / 3.0 * math.pi * R ** 3, math.pi * R ** 2
    else:
        m, area = 400.0 * size[0] * size[1] * size[2], size[0] * size[1]
    C = RHO * G * area
    omega_n, c = natural_frequency(shape, size, draft, z_g, "heave", m, C)
    assert c.omega == omega_n
    assert omega_n ** 2 * (m + c.added_mass[2, 2]) == pytest.approx(C, rel=2e-4)
    ref_omega, ref_a33, ref_b33 = NATURAL[case]
    assert omega_n == pytest.approx(ref_omega, rel=0.01)
    assert c.added_mass[2, 2] == pytest.approx(ref_a33, rel=0.04)
    assert c.damping[2, 2] == pytest.approx(ref_b33, rel=0.10)


def test_roll_natural_frequency_of_the_box_about_its_centre():
    """Roll of the box 8 x 3 x 1.5 m, density 400, about G at its centre: GM = KB + BM - KG = 0.3 + 1.25 - 0.75 =
    0.8 m, C44 = rho g V GM, I44 = m (B^2 + H^2) / 12 = 13500 kg m^2. capytaine's fixed point (--reference):
    omega_n = 2.25195 rad/s (T = 2.7901 s), A44_G = 8784.5 kg m^2. Tolerance 1.5% in omega_n: A44_G is good to
    ~4% (the test above) and is 39% of the total inertia."""
    m = 400.0 * 8.0 * 3.0 * 1.5
    C = RHO * G * (8.0 * 3.0 * 0.6) * 0.8
    omega_n, c = natural_frequency("box", (8.0, 3.0, 1.5), 0.6, 0.15, "roll", m * (9.0 + 2.25) / 12.0, C)
    assert omega_n == pytest.approx(2.25195, rel=0.015)
    assert c.added_mass[3, 3] == pytest.approx(8784.5, rel=0.04)
    turned, _ = natural_frequency("box", (3.0, 8.0, 1.5), 0.6, 0.15, 4, m * (9.0 + 2.25) / 12.0, C)
    assert turned == pytest.approx(omega_n, rel=1e-9)    # the same box turned: its pitch is this roll

"""Dam-break surge front against Martin & Moyce (1952) and Ritter (1892), written as a dependency-free SVG.

    python -m water_sim.bench.dam_break_plot --out docs/dam_break_front.svg [--divisions 20] [--solvers wcsph pbf dfsph]

2D dam break with n^2 = 2: a column a wide and 2a high (a = 0.25 m) against the x = 0 wall of a 1.25 m tank, in
Martin & Moyce's dimensionless variables Z = x_front / a and T = t sqrt(2 g / a); the front is the largest particle x
plus half a spacing. Martin & Moyce's points: Phil. Trans. R. Soc. A 244 (1952) 312-324, Fig. 3, n^2 = 2, as
digitised in PySPH's examples/db_exp_data.py (``mm_data_2``). Ritter's dry-bed front (inviscid shallow water)
x = a + 2 sqrt(g h0) t with the initial depth h0 = 2a is Z = 1 + 2 T in these variables; the line Z = 1 + sqrt(2) T
(h0 = a, the bound test_dam_break.py checks) is drawn too, dotted: it is slower, so staying below it is the stricter
test.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

MARTIN_MOYCE_N2_2 = np.array([   # T = t sqrt(2 g / a), Z = x_front / a (the five points up to T = 3.35)
    [0.832, 1.217],
    [1.219, 1.474],
    [1.997, 2.292],
    [2.547, 2.995],
    [3.345, 4.134],
])
A = 0.25
G = 9.81
T_SCALE = math.sqrt(2 * G / A)     # T = t T_SCALE
COLOURS = {"wcsph": "#1f77b4", "pbf": "#2ca02c", "dfsph": "#d62728", "lennard_jones": "#9467bd"}


def dam_break_fluid(solver: str, divisions: int = 20, **extra):
    from water_sim.particles import ParticleFluid, SPHConfig
    dx = A / divisions
    return ParticleFluid(SPHConfig(scene="dam_break", solver=solver, particle_spacing=dx, column_width=A,
                                   column_height=2 * A, tank_length=1.25, tank_height=0.6, **extra))


def front(fluid) -> float:
    """Z = (largest particle x + spacing / 2) / a."""
    return (float(fluid.positions[:, 0].max()) + 0.5 * fluid.config.particle_spacing) / A


def front_history(solver: str, times_T, divisions: int = 20, **extra):
    """[(T, Z, t reached, mean density error, max density error)] at the dimensionless times_T."""
    f = dam_break_fluid(solver, divisions, **extra)
    rows = []
    for T in times_T:
        f.advance_to(T / T_SCALE)
        if f.failed:
            raise RuntimeError(f"{solver} failed: {f.failed}")
        mean, mx = f.density_error()
        rows.append((float(T), front(f), f.t, mean, mx))
    return rows


def ritter(T):
    """Ritter's dry-bed front, h0 = 2a: Z = 1 + 2 T."""
    return 1.0 + 2.0 * np.asarray(T, np.float64)


# --- a minimal SVG line plot -------------------------------------------------------------------------------

def _ticks(lo, hi, step):
    k0 = math.ceil(lo / step - 1e-9)
    k1 = math.floor(hi / step + 1e-9)
    return [k * step for k in range(k0, k1 + 1)]


def svg_plot(series, points, lines, xlim, ylim, xlabel, ylabel, title, width=720, height=520) -> str:
    """series: [(label, colour, xs, ys)] polylines; points: [(label, colour, xs, ys)] markers; lines: [(label,
    colour, dash, xs, ys)] reference polylines. Returns the SVG text."""
    ml, mr, mt, mb = 70, 20, 40, 60
    pw, ph = width - ml - mr, height - mt - mb
    (x0, x1), (y0, y1) = xlim, ylim

    def X(x):
        return ml + (x - x0) / (x1 - x0) * pw

    def Y(y):
        return mt + ph - (y - y0) / (y1 - y0) * ph

    def poly(xs, ys):
        pts = [(X(x), Y(y)) for x, y in zip(xs, ys) if x0 <= x <= x1 and y0 <= y <= y1]
        return " ".join(f"{a:.1f},{b:.1f}" for a, b in pts)

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="13">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{width / 2:.0f}" y="22" text-anchor="middle" font-size="15">{escape(title)}</text>']
    for t in _ticks(x0, x1, 0.5):
        out.append(f'<line x1="{X(t):.1f}" y1="{mt}" x2="{X(t):.1f}" y2="{mt + ph}" stroke="#e5e5e5"/>')
        out.append(f'<line x1="{X(t):.1f}" y1="{mt + ph}" x2="{X(t):.1f}" y2="{mt + ph + 5}" stroke="black"/>')
        out.append(f'<text x="{X(t):.1f}" y="{mt + ph + 20}" text-anchor="middle">{t:g}</text>')
    for t in _ticks(y0, y1, 1.0):
        out.append(f'<line x1="{ml}" y1="{Y(t):.1f}" x2="{ml + pw}" y2="{Y(t):.1f}" stroke="#e5e5e5"/>')
        out.append(f'<line x1="{ml - 5}" y1="{Y(t):.1f}" x2="{ml}" y2="{Y(t):.1f}" stroke="black"/>')
        out.append(f'<text x="{ml - 9}" y="{Y(t) + 4:.1f}" text-anchor="end">{t:g}</text>')
    out.append(f'<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="black"/>')
    out.append(f'<text x="{ml + pw / 2:.0f}" y="{height - 15}" text-anchor="middle">{escape(xlabel)}</text>')
    out.append(f'<text x="18" y="{mt + ph / 2:.0f}" text-anchor="middle" '
               f'transform="rotate(-90 18 {mt + ph / 2:.0f})">{escape(ylabel)}</text>')
    legend = []
    for label, colour, dash, xs, ys in lines:
        out.append(f'<polyline points="{poly(xs, ys)}" fill="none" stroke="{colour}" stroke-width="1.5" '
                   f'stroke-dasharray="{dash}"/>')
        legend.append(("line", label, colour, dash))
    for label, colour, xs, ys in series:
        out.append(f'<polyline points="{poly(xs, ys)}" fill="none" stroke="{colour}" stroke-width="2"/>')
        legend.append(("line", label, colour, ""))
    for label, colour, xs, ys in points:
        for x, y in zip(xs, ys):
            out.append(f'<circle cx="{X(x):.1f}" cy="{Y(y):.1f}" r="5" fill="none" stroke="{colour}" '
                       f'stroke-width="2"/>')
        legend.append(("point", label, colour, ""))
    lx, ly = ml + 15, mt + 15
    out.append(f'<rect x="{lx - 8}" y="{ly - 12}" width="330" height="{20 * len(legend) + 6}" fill="white" '
               f'stroke="#999"/>')
    for k, (kind, label, colour, dash) in enumerate(legend):
        y = ly + 20 * k
        if kind == "line":
            out.append(f'<line x1="{lx}" y1="{y}" x2="{lx + 30}" y2="{y}" stroke="{colour}" stroke-width="2" '
                       f'stroke-dasharray="{dash}"/>')
        else:
            out.append(f'<circle cx="{lx + 15}" cy="{y}" r="5" fill="none" stroke="{colour}" stroke-width="2"/>')
        out.append(f'<text x="{lx + 40}" y="{y + 4}">{escape(label)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m water_sim.bench.dam_break_plot", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs/dam_break_front.svg", help="SVG file to write")
    parser.add_argument("--divisions", type=int, default=20, help="particles across the column width a (>= 20)")
    parser.add_argument("--solvers", nargs="*", default=["wcsph", "pbf", "dfsph"])
    parser.add_argument("--t-max", type=float, default=3.4, help="last T")
    args = parser.parse_args(argv)
    times = np.round(np.arange(0.1, args.t_max + 1e-9, 0.1), 3)
    series = []
    for solver in args.solvers:
        rows = front_history(solver, times, args.divisions)
        at = {round(r[0], 3): r[1] for r in rows}
        devs = [f"{100 * (np.interp(T, times, [r[1] for r in rows]) - Z) / Z:+.0f}%" for T, Z in MARTIN_MOYCE_N2_2]
        print(f"{solver}: Z at T = 1, 2, 3: {at.get(1.0, float('nan')):.2f} {at.get(2.0, float('nan')):.2f} "
              f"{at.get(3.0, float('nan')):.2f}; vs Martin & Moyce at their T: {' '.join(devs)}; max mean density "
              f"error {100 * max(r[3] for r in rows):.2f}%")
        series.append((f"{solver.upper()} (a/{args.divisions}, 2D)", COLOURS.get(solver, "black"),
                       [0.0] + [r[0] for r in rows], [1.0] + [r[1] for r in rows]))
    T = np.array([0.0, args.t_max + 0.1])
    lines = [("Ritter 1892, h0 = 2a: Z = 1 + 2T", "black", "8 5", T, ritter(T)),
             ("Z = 1 + √2 T (h0 = a, the tests' bound)", "#777", "2 4", T, 1.0 + math.sqrt(2.0) * T)]
    points = [("Martin & Moyce 1952, n² = 2", "black", MARTIN_MOYCE_N2_2[:, 0], MARTIN_MOYCE_N2_2[:, 1])]
    svg = svg_plot(series, points, lines, (0.0, 3.5), (1.0, 8.0), "T = t √(2g/a)", "Z = x_front / a",
                   "Dam break n² = 2 (2D): surge front, Z = x_front / a")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(svg, encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Plots of the analysis, written as PNG: the arm with its ellipse or ellipsoid of gyration,
the redundancy sweep (Fig. 2) and the stiffness feasibility regions (Fig. 3).

Each plot is drawn on its own :class:`matplotlib.figure.Figure`, so the caller's pyplot
backend and figures are never touched; matplotlib is imported only when a plot is drawn.
Each function writes ``path`` and returns the Figure. Lengths in m (base frame), masses in
kg, angles in deg. Legends sit under the axes, so they never cover a curve.
"""

import math

import numpy as np

from ..arm.geometry import wrap
from .evaluate import Evaluator
from .matrices import mobility, principal
from .report import number, vector

__all__ = ["plot_analysis", "plot_redundancy", "plot_feasibility"]

_DPI = 110


def _figure(size):
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


def _legend_below(fig, ncols):
    """One legend for every labelled artist of ``fig``, under the axes: it covers nothing."""
    fig.legend(loc="outside lower center", ncols=ncols, fontsize=8)


def _masses_text(masses):
    return ", ".join(number(m) for m in masses) + " kg"


def _draw_planar(ax, pts, W, scale, color="C0", label=None, ellipse_label=None):
    """Arm segments (points 2×k, m) and the ellipse of gyration of the 2×2 W at the tip,
    semi-axes ``scale``·√(mass); where a mass is infinite (a singular arm), the axes alone,
    the infinite one dashed at twice the finite one's length."""
    from matplotlib.patches import Ellipse

    ax.plot(pts[0], pts[1], "-o", color=color, lw=2, ms=4, label=label)
    masses, dirs, gy = principal(W)
    tip = pts[:, -1]
    if np.all(np.isfinite(gy)):
        ang = math.degrees(math.atan2(dirs[0][1], dirs[0][0]))
        ax.add_patch(Ellipse(tip, 2 * scale * gy[0], 2 * scale * gy[1], angle=ang,
                             fill=False, color=color, lw=1.5, label=ellipse_label))
    else:
        longest = 2 * max(gy[np.isfinite(gy)], default=1.0)
        infinite = "infinite mass along the dashed axis" if ellipse_label else None
        for g, d in zip(gy, dirs):
            finite = math.isfinite(g)
            half = scale * (g if finite else longest)
            ax.plot(*np.array([tip - half * d, tip + half * d]).T, color=color, lw=1.5,
                    ls="-" if finite else "--", label=ellipse_label if finite else infinite)


def _gyration_scale(reach, gys):
    finite = [g for g in np.ravel(gys) if math.isfinite(g)]
    return 0.25 * reach / max(finite) if finite and max(finite) > 0 else 1.0


def _label_plane(ax):
    ax.set_aspect("equal")
    ax.set_xlabel("base x (m)")
    ax.set_ylabel("base y (m)")


def plot_analysis(model, q, result, path, ev=None):
    """Draw the arm at q with its ellipse (planar) or ellipsoid axes (spatial) of gyration,
    semi-axes ∝ √(apparent mass), scaled so the largest is a quarter of the arm's reach.
    The ellipse or ellipsoid is that of the linear block of W: a force without moment."""
    ev = ev or Evaluator(model)
    pts = ev.points(q)
    reach = np.linalg.norm(np.diff(pts, axis=1), axis=0).sum() or 1.0
    lin = model.task.linear
    W = np.asarray(result["mobility"])[:lin, :lin]  # force without moment at the tool
    masses, dirs, gy = principal(W)
    scale = _gyration_scale(reach, gy)
    fig = _figure((6.5, 7))
    if model.task.planar:
        ax = fig.add_subplot()
        _draw_planar(ax, pts[:2], W, scale, label="arm (base, joints, tool point)",
                     ellipse_label=f"ellipse of gyration, principal masses "
                                   f"{_masses_text(masses)}")
        ax.plot(*pts[:2, 0], "ks", ms=6, label="base origin")
        _label_plane(ax)
    else:
        ax = fig.add_subplot(projection="3d")
        ax.plot(*pts, "-o", color="C0", lw=2, ms=4, label="arm (base, joints, tool point)")
        ax.plot(*pts[:, :1], "ks", ms=6, label="base origin")
        tip = pts[:, -1]
        for k, (g, d) in enumerate(zip(gy, dirs)):
            half = scale * (g if math.isfinite(g) else 2 * max(gy[np.isfinite(gy)], default=1))
            seg = np.array([tip - half * d, tip + half * d]).T
            ax.plot(*seg, color=f"C{k + 1}", lw=2,
                    label=f"principal axis, mass {number(masses[k])} kg")
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        sphere = np.array([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
        if np.all(np.isfinite(gy)):
            ell = np.einsum("ji,j,jab->iab", dirs, scale * gy, sphere) + tip[:, None, None]
            ax.plot_wireframe(*ell, color="0.6", lw=0.4, label="ellipsoid of gyration")
        lo, hi = pts.min(axis=1), pts.max(axis=1)
        mid, half = (lo + hi) / 2, max((hi - lo).max() / 2, 0.25 * reach) * 1.1
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("base x (m)")
        ax.set_ylabel("base y (m)")
        ax.set_zlabel("base z (m)")
    shape = "ellipse" if model.task.planar else "ellipsoid"
    ax.set_title(f"{model.name}: {shape} of gyration for a force at the tool\n(semi-axes ∝ "
                 f"√mass, the largest drawn at a quarter of the reach)", fontsize=10)
    _legend_below(fig, 1 if model.task.planar else 2)
    fig.savefig(path, dpi=_DPI)
    return fig


def _with_gaps(x, *ys):
    """x sorted, and NaN rows inserted where x jumps by more than 1.5 of its usual step,
    so that plotted lines break across unreachable stretches."""
    order = np.argsort(x)
    x, ys = x[order], [np.asarray(y, dtype=float)[order] for y in ys]
    if len(x) < 3:
        return (x, *ys)
    step = np.median(np.diff(x))
    cut = np.flatnonzero(np.diff(x) > 1.5 * step) + 1
    return (np.insert(x, cut, np.nan), *[np.insert(y, cut, np.nan) for y in ys])


def _shown(sweep, phi):
    """The sweep's (φ, q, elbow) nearest each requested (φ, elbow) pair; default the pair
    of the largest 90° ratio and their midpoint."""
    nr = sweep["ninety_degree_ratio"]
    if phi is None and nr["ratio"] is not None:
        a, c = nr["phi"]
        phi = [(ph, nr["elbow"]) for ph in (a, float(wrap(a + wrap(c - a) / 2)), c)]
    shown = []
    for ph, elbow in phi or []:
        b = next(b for b in sweep["branches"] if b["elbow"] == elbow)
        gap = np.abs(wrap(b["phi"] - ph))
        if len(gap) and gap.min() < 1e-6:
            k = int(np.argmin(gap))
            shown.append((b["phi"][k], b["q"][k], elbow))
    return shown


def plot_redundancy(model, sweep, path, ev=None, phi=None):
    """Fig. 2-style: the arm at a few distal angles with its ellipses of gyration at the
    fixed end-point (``phi``: (angle, elbow) pairs; default the pair of the largest 90°
    ratio and their midpoint), and the masses along the sweep, the drawn angles marked."""
    from matplotlib.ticker import FormatStrFormatter

    ev = ev or Evaluator(model)
    fig = _figure((12, 6.5))
    ax, bx = fig.subplots(1, 2, width_ratios=(1, 1.6))
    shown = _shown(sweep, phi)
    Ws = [mobility(ev.J(q), ev.I(q)) for _, q, _ in shown]
    reach = np.linalg.norm(np.diff(ev.points(np.zeros(model.n)), axis=1), axis=0).sum()
    scale = _gyration_scale(reach, [principal(W)[2] for W in Ws])
    for k, ((ph, q, elbow), W) in enumerate(zip(shown, Ws)):
        sign = "+" if elbow > 0 else "-"
        _draw_planar(ax, ev.points(q)[:2], W, scale, color=f"C{k}",
                     label=f"phi = {math.degrees(ph):.0f} deg, elbow {sign}: masses "
                           f"{_masses_text(principal(W)[0])}")
        bx.axvline(math.degrees(ph), color=f"C{k}", lw=1.5, ls=":")
    x, sh = sweep["x"], sweep["shoulder"]
    ax.plot(*np.array([x, x + 0.15 * reach * sweep["radial"]]).T, "k-", lw=1,
            label="radial direction")
    ax.plot(*sh, "ks", ms=6, label="shoulder (joint 1)")
    _label_plane(ax)
    ax.set_title(f"{model.name}: end-point fixed at {vector(x)} m;\nellipses of gyration, "
                 f"semi-axes ∝ √mass", fontsize=10)
    for b in sweep["branches"]:
        if not len(b["phi"]):
            continue
        style = "-" if b["elbow"] > 0 else "--"
        deg, radial, tangential = _with_gaps(np.degrees(b["phi"]), b["radial_mass"],
                                             b["tangential_mass"])
        sign = "+" if b["elbow"] > 0 else "-"
        bx.plot(deg, radial, "C3" + style, label=f"radial, elbow {sign}")
        bx.plot(deg, tangential, "C4" + style, label=f"tangential, elbow {sign}")
    bx.set_yscale("log")
    bx.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    bx.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
    bx.set_xlim(-185, 185)  # a margin: a dotted line at ±180 stays visible
    bx.set_xticks(np.arange(-180, 181, 45))
    bx.set_xlabel("distal link angle phi (deg, from base x)")
    bx.set_ylabel("apparent mass at the end-point (kg)")
    bx.grid(True, which="both", alpha=0.3)
    nr = sweep["ninety_degree_ratio"]
    title = "apparent masses; dotted: the angles drawn at left"
    if nr["ratio"] is not None:
        title += f"\nlargest radial change over 90 deg: x{nr['ratio']:.2f}"
    bx.set_title(title, fontsize=10)
    _legend_below(fig, 3)
    fig.savefig(path, dpi=_DPI)
    return fig


def _matrix_text(K):
    return "[" + "; ".join(", ".join(f"{v:g}" for v in row) for row in np.asarray(K)) + "]"


def plot_feasibility(model, res, path, ev=None):
    """Two workspace panels: end-points where K_x is producible without (Kt = 0) and with
    the biarticular stiffness, over the grid."""
    ev = ev or Evaluator(model)
    fig = _figure((11, 6))
    x = res["x"].reshape(-1, 2)
    ok = res["with_biarticular"]["feasible"].ravel()
    xs = np.array([ev.x(q).ravel() for q in res["without_biarticular"]["points"]])
    xs = xs.reshape(-1, 2)
    shoulder = ev.points(np.zeros(model.n))[:2, 1]
    panels = (("without biarticular stiffness (Kt = 0)", "feasible without Kt", xs, "C3", "o"),
              ("with biarticular stiffness Kt >= 0", "feasible with Kt", x[ok], "C0", "."))
    for k, (title, label, feasible, color, marker) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.plot(x[:, 0], x[:, 1], ".", color="0.85", ms=3,
                label="grid end-points" if k == 0 else None)
        ax.plot(feasible[:, 0], feasible[:, 1], marker, color=color, ms=4, label=label)
        ax.plot(*shoulder, "ks", ms=6, label="shoulder (joint 1)" if k == 0 else None)
        _label_plane(ax)
        ax.set_title(title, fontsize=10)
    fig.suptitle(f"{model.name}: where K_x = {_matrix_text(res['K'])} N/m comes from "
                 f"actuator stiffnesses Ks, Ke, Kt >= 0 alone", fontsize=11)
    _legend_below(fig, 4)
    fig.savefig(path, dpi=_DPI)
    return fig

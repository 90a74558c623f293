"""Plots of the analysis, written as PNG: the arm with its ellipse or ellipsoid of gyration,
the redundancy sweep (Fig. 2) and the stiffness feasibility regions (Fig. 3).

Each plot is drawn on its own :class:`matplotlib.figure.Figure`, so the caller's pyplot
backend and figures are never touched; matplotlib is imported only when a plot is drawn.
"""

import math

import numpy as np

from .evaluate import Evaluator
from .matrices import mobility, principal
from .redundancy import wrap
from .report import number, vector

__all__ = ["plot_analysis", "plot_redundancy", "plot_feasibility"]


def _figure(size):
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


def _draw_planar(ax, pts, W, scale, color="C0", label=None):
    """Arm segments (points 2×k) and the ellipse of gyration of the 2×2 W at the tip."""
    from matplotlib.patches import Ellipse

    ax.plot(pts[0], pts[1], "-o", color=color, lw=2, ms=4, label=label)
    masses, dirs, gy = principal(W)
    tip = pts[:, -1]
    if np.all(np.isfinite(gy)):
        ang = math.degrees(math.atan2(dirs[0][1], dirs[0][0]))
        ax.add_patch(Ellipse(tip, 2 * scale * gy[0], 2 * scale * gy[1], angle=ang,
                             fill=False, color=color, lw=1.5))
    else:
        for g, d in zip(gy, dirs):
            half = scale * (g if math.isfinite(g) else 1e3)
            ax.plot(*np.array([tip - half * d, tip + half * d]).T, color=color, lw=1.5)


def _gyration_scale(reach, gys):
    finite = [g for g in np.ravel(gys) if math.isfinite(g)]
    return 0.25 * reach / max(finite) if finite and max(finite) > 0 else 1.0


def plot_analysis(model, q, result, path, ev=None):
    """Draw the arm at q with its ellipse (planar) or ellipsoid axes (spatial) of gyration,
    semi-axes ∝ √(apparent mass), scaled so the largest is a quarter of the arm's reach."""
    ev = ev or Evaluator(model)
    pts = ev.points(q)
    reach = np.linalg.norm(np.diff(pts, axis=1), axis=0).sum() or 1.0
    lin = model.task.linear
    W = np.asarray(result["mobility"])[:lin, :lin]  # force without moment at the tool
    fig = _figure((6, 6))
    if model.task.planar:
        ax = fig.add_subplot()
        scale = _gyration_scale(reach, principal(W)[2])
        _draw_planar(ax, pts[:2], W, scale)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    else:
        ax = fig.add_subplot(projection="3d")
        ax.plot(*pts, "-o", color="C0", lw=2, ms=4)
        masses, dirs, gy = principal(W)
        scale = _gyration_scale(reach, gy)
        tip = pts[:, -1]
        for k, (g, d) in enumerate(zip(gy, dirs)):
            half = scale * (g if math.isfinite(g) else 2 * max(gy[np.isfinite(gy)], default=1))
            seg = np.array([tip - half * d, tip + half * d]).T
            ax.plot(*seg, color=f"C{k + 1}", lw=2, label=f"{number(masses[k])} kg")
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        sphere = np.array([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
        if np.all(np.isfinite(gy)):
            ell = np.einsum("ji,j,jab->iab", dirs, scale * gy, sphere) + tip[:, None, None]
            ax.plot_wireframe(*ell, color="0.6", lw=0.4)
        lo, hi = pts.min(axis=1), pts.max(axis=1)
        mid, half = (lo + hi) / 2, max((hi - lo).max() / 2, 0.25 * reach) * 1.1
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.legend(title="principal masses, force at the tool", fontsize=8)
    shape = "ellipse" if model.task.planar else "ellipsoid"
    ax.set_title(f"{model.name}: {shape} of gyration (semi-axes ∝ √mass)", fontsize=10)
    fig.savefig(path, dpi=110)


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


def plot_redundancy(model, sweep, path, ev=None, phi=None):
    """Fig. 2-style: the arm at a few distal angles with its ellipses of gyration at the
    fixed end-point (``phi``: (angle, elbow) pairs; default the pair of the largest 90°
    ratio and their midpoint), and the masses along the sweep."""
    ev = ev or Evaluator(model)
    fig = _figure((12, 5.5))
    ax, bx = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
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
    Ws = [mobility(ev.J(q), ev.I(q)) for _, q, _ in shown]
    reach = np.linalg.norm(np.diff(ev.points(np.zeros(model.n)), axis=1), axis=0).sum()
    scale = _gyration_scale(reach, [principal(W)[2] for W in Ws])
    for k, ((ph, q, elbow), W) in enumerate(zip(shown, Ws)):
        _draw_planar(ax, ev.points(q)[:2], W, scale, color=f"C{k}",
                     label=f"phi = {math.degrees(ph):.0f} deg, elbow {'+' if elbow > 0 else '-'}")
    x, sh = sweep["x"], sweep["shoulder"]
    ax.plot(*np.array([x, x + 0.15 * reach * sweep["radial"]]).T, "k-", lw=1)
    ax.plot(*sh, "ks", ms=6)
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{model.name}: end-point fixed at {vector(x)} m", fontsize=10)
    for b in sweep["branches"]:
        if not len(b["phi"]):
            continue
        style = "-" if b["elbow"] > 0 else "--"
        deg, radial, tangential = _with_gaps(np.degrees(b["phi"]), b["radial_mass"],
                                             b["tangential_mass"])
        sign = "+" if b["elbow"] > 0 else "-"
        bx.plot(deg, radial, "C3" + style, label=f"radial, elbow {sign}")
        bx.plot(deg, tangential, "C0" + style, label=f"tangential, elbow {sign}")
    bx.set_yscale("log")
    bx.set_xlabel("distal link angle phi (deg)")
    bx.set_ylabel("apparent mass (kg)")
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(fontsize=8)
    if nr["ratio"] is not None:
        bx.set_title(f"largest radial change over 90 deg: x{nr['ratio']:.2f}", fontsize=10)
    fig.savefig(path, dpi=110)


def plot_feasibility(model, res, path):
    """Two workspace panels: end-points where K_x is producible without (Kt = 0) and with
    the biarticular stiffness, over the grid."""
    fig = _figure((11, 5.5))
    x = res["x"].reshape(-1, 2)
    ok = res["with_biarticular"]["feasible"].ravel()
    Q = res["without_biarticular"]["points"]
    ev = Evaluator(model)
    xs = np.array([ev.x(q).ravel() for q in Q]).reshape(-1, 2)
    for k, title in enumerate(("without biarticular (Kt = 0)", "with biarticular Kt >= 0")):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.plot(x[:, 0], x[:, 1], ".", color="0.85", ms=3, label="grid end-points")
        if k == 0:
            ax.plot(xs[:, 0], xs[:, 1], "o", color="C3", ms=4, label="feasible")
        else:
            ax.plot(x[ok, 0], x[ok, 1], ".", color="C0", ms=4, label="feasible")
        ax.plot(0, 0, "ks", ms=6)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{model.name}: {title}", fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
    fig.savefig(path, dpi=110)

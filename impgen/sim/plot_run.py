"""The PNG of a closed-loop run, drawn on a ``matplotlib.figure.Figure`` (the caller's
pyplot backend is left alone). Each panel has one unit: positions in m, angles in rad,
forces in N, torques in N·m; the arm is drawn thick and pale, the target thin on top of it,
and the deviation (target ⊖ arm) has panels of its own, since at the scale of the motion
the two curves coincide."""

import numpy as np

from ..verify import reference
from ..contracts import JointKind
from ..arm.geometry import rotvec

__all__ = ["plot"]

_ARM = {"lw": 3.0, "alpha": 0.45}  # thick, pale
_TARGET = {"lw": 1.0, "zorder": 3}  # thin, on top


def _legend(ax, ncol=3):
    """A legend under the axes, where it covers no curve."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol,
                  frameon=False)


def _angles(result, R):
    """Orientation change from the start (rows, k), rad: unwrapped φ or the rotation vector
    of R(t)·R(0)ᵀ."""
    if result.setup.task.planar:
        return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))[:, None] - np.arctan2(
            R[0, 1, 0], R[0, 0, 0])
    return np.array([rotvec(R[k] @ R[0].T) for k in range(len(R))])


def _motion(ax, result, colors, angular):
    """Displacement from the start: the arm thick, the target thin on top, X0 dotted."""
    r, t = result, result.arm.t
    lin = r.setup.task.linear
    names = [a for a in r.setup.axes if (a in ("phi", "rx", "ry", "rz")) == angular]
    if angular:
        arm = _angles(r, r.arm.R)
        tgt = None if r.target is None else _angles(r, r.target.R)
        x0 = None
    else:
        start = r.arm.p[0]
        arm = r.arm.p[:, :lin] - start[:lin]
        tgt = None if r.target is None else r.target.p[:, :lin] - start[:lin]
        x0 = r.arm.x0[:, :lin] - start[:lin]
    for i, name in enumerate(names):
        c = colors[(i + (lin if angular else 0)) % len(colors)]
        ax.plot(t, arm[:, i], color=c, label=f"{name} arm", **_ARM)
        if tgt is not None:
            ax.plot(t, tgt[:, i], color=c, label=f"{name} target", **_TARGET)
        if x0 is not None:
            ax.plot(t, x0[:, i], ":", color=c, lw=1)
    what = "orientation change" if angular else "end-point displacement"
    ax.set(title=f"{what}\n(thick: arm, thin: target" + ("" if angular else ", dotted: X0")
           + ")", xlabel="t [s]", ylabel="rad" if angular else "m")
    _legend(ax)


def _deviation(ax, result, colors, angular):
    r, dev = result, result.deviation
    lin = r.setup.task.linear
    cols = range(lin, len(r.setup.axes)) if angular else range(lin)
    for i in cols:
        c = colors[i % len(colors)]
        ax.plot(r.arm.t, dev.values[:, i], color=c, lw=1.5, label=r.setup.axes[i])
        if dev.predicted is not None:
            ax.plot(r.arm.t, dev.predicted[:, i], ":", color="k", lw=1, zorder=3)
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set(title="deviation, target minus arm" + ("\n(dotted: predicted)" if
                                                  dev.predicted is not None else ""),
           xlabel="t [s]", ylabel="rad" if angular else "m")
    _legend(ax, 6)


def _joints(ax, result, values, title, units):
    """One curve per joint; the unit of each in its label when revolute and prismatic mix."""
    kinds = [b.kind for b in result.model.bodies]
    mixed = len(set(kinds)) > 1
    for j, name in enumerate(result.setup.joints):
        ax.plot(result.arm.t, values[:, j],
                label=name + (f" [{units[kinds[j] is JointKind.PRISMATIC]}]" if mixed else ""))
    ylabel = " / ".join(units) + " (see legend)" if mixed else units[
        kinds[0] is JointKind.PRISMATIC]
    ax.set(title=title, xlabel="t [s]", ylabel=ylabel)
    _legend(ax, 2 if mixed else 4)


def _wrench(ax, result, colors, angular):
    r, names = result, result.setup.axes
    lin = r.setup.task.linear
    cols = range(lin, len(names)) if angular else range(lin)
    label = {"x": "fx", "y": "fy", "z": "fz", "phi": "tz", "rx": "tx", "ry": "ty", "rz": "tz"}
    for i in cols:
        c = colors[i % len(colors)]
        ax.plot(r.arm.t, r.arm.f_int[:, i], color=c, label=f"{label[names[i]]} arm", **_ARM)
        if r.target is not None:
            ax.plot(r.arm.t, r.target.f_int[:, i], color=c, label=f"{label[names[i]]} target",
                    **_TARGET)
    ax.set(title="interface " + ("torque" if angular else "force") + " F_int\n(thick: arm, "
           "thin: target)", xlabel="t [s]", ylabel="N*m" if angular else "N")
    _legend(ax)


def _commands(ax, result, colors):
    """The commands applied (after the stateful step's filter and tank), and requested."""
    r = result
    for i, name in enumerate(r.command_names):
        c = colors[i % len(colors)]
        ax.plot(r.arm.t, r.arm.c[:, i], color=c, lw=1.5, label=f"{name} applied")
        if r.arm.c_request is not None:
            ax.plot(r.arm.t, r.arm.c_request[:, i], ":", color=c, lw=1,
                    label=f"{name} requested")
    ax.set(title="commands c", xlabel="t [s]", ylabel="as declared")
    _legend(ax, 2)


def _energy(ax, result, colors):
    """The arm's budget: H, T, H + T and what it may reach, H(0) + T(0) + port + motion."""
    b, t = result.budget, result.arm.t
    ax.plot(t, b.H, color=colors[0], lw=1.5, label="H")
    ax.plot(t, b.T, color=colors[1], lw=1.5, label="T (tank)")
    ax.plot(t, b.H + b.T, color=colors[2], lw=1.5, label="H + T")
    ax.plot(t, b.allowed, ":", color="k", lw=1, label="H(0) + T(0) + in")
    ax.set(title="energy at the arm's measured state\n(in: through the port, and the "
           "commanded motion)", xlabel="t [s]", ylabel="J")
    _legend(ax, 2)


def _excess(ax, result, colors):
    """H + T − (H(0) + T(0) + in) of the arm (thick) and of the target model (thin)."""
    t = result.arm.t
    ax.plot(t, result.budget.excess, color=colors[3], label="arm", **_ARM)
    ax.plot(t, result.target_budget.excess, color=colors[3], label="target", **_TARGET)
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set(title="excess H + T - (H(0) + T(0) + in)\n(thick: arm, thin: target; at most 0 "
           "for a passive target)", xlabel="t [s]", ylabel="J")
    _legend(ax)


def _snapshots(p, count=5):
    """Row indices at equal shares of the end-point's path length (first and last row)."""
    path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if path[-1] == 0.0:
        return np.linspace(0, len(p) - 1, count).astype(int)
    return np.searchsorted(path, np.linspace(0.0, path[-1], count)).clip(0, len(p) - 1)


def _arm_points(model, q):
    """Base, joint origins and tool point (k×3) at configuration q, base frame."""
    frames = reference.link_frames(model, q)
    pts, parent = [np.zeros(3)], np.eye(4)
    for body, frame in zip(model.bodies, frames):
        pts.append((parent @ body.origin)[:3, 3])
        parent = frame
    pts.append(frames[-1][:3, 3])
    pts.append((frames[-1] @ model.tool)[:3, 3])
    return np.array(pts)


def _planar_arm(ax, result, colors):
    r, t = result, result.arm.t
    snaps = _snapshots(r.arm.p)
    for k in snaps:
        pts = _arm_points(r.model, r.arm.q[k])
        ax.plot(pts[:, 0], pts[:, 1], "o-", alpha=0.3 + 0.7 * k / (len(t) - 1), color="k",
                lw=2, ms=4)
    ax.plot(r.arm.p[:, 0], r.arm.p[:, 1], color=colors[0], label="end-point", **_ARM)
    if r.target is not None:
        ax.plot(r.target.p[:, 0], r.target.p[:, 1], color=colors[1], label="target",
                **_TARGET)
    if r.wall is not None:
        n, pt = r.wall["normal"], r.wall["point"]
        tangent = np.array([-n[1], n[0], 0.0])
        ends = np.array([pt - 0.2 * tangent, pt + 0.2 * tangent])
        ax.plot(ends[:, 0], ends[:, 1], color="brown", lw=3, label="wall")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(title="arm at t = " + ", ".join(f"{t[k]:.2g}" for k in snaps) + " s",
           xlabel="x [m]", ylabel="y [m]")
    _legend(ax)


def _path(ax, result, colors):
    r = result
    p = r.arm.p
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colors[0], label="end-point", **_ARM)
    if r.target is not None:
        q = r.target.p
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color=colors[1], label="target", **_TARGET)
    ax.scatter(*p[0], color="k", s=12, label="start")
    ax.set(title="end-point path", xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
    ax.tick_params(labelsize=6)
    ax.set_box_aspect(None, zoom=0.8)
    _legend(ax)


def plot(result, path):
    """PNG of the run at ``path``: end-point motion of arm and target (position, and
    orientation apart), the deviation with its prediction, the interface force (and
    torque), joint torques and positions, and the arm drawn at a few instants (planar tasks)
    or the end-point path in 3-D; with an energy budget, the commands, the arm's energies
    and the excess of the arm and of the target model."""
    from matplotlib import rcParams
    from matplotlib.figure import Figure

    r, task = result, result.setup.task
    colors = rcParams["axes.prop_cycle"].by_key()["color"]
    panels = [lambda ax: _motion(ax, r, colors, False)]
    if task.angular:
        panels.append(lambda ax: _motion(ax, r, colors, True))
    panels.append(None)  # the arm or its path, drawn last with its projection
    if r.deviation is not None:
        panels.append(lambda ax: _deviation(ax, r, colors, False))
        if task.angular:
            panels.append(lambda ax: _deviation(ax, r, colors, True))
    panels.append(lambda ax: _wrench(ax, r, colors, False))
    if task.angular:
        panels.append(lambda ax: _wrench(ax, r, colors, True))
    panels.append(lambda ax: _joints(ax, r, r.arm.tau, "joint torques T_act", ("N*m", "N")))
    panels.append(lambda ax: _joints(ax, r, r.arm.q, "joint positions q", ("rad", "m")))
    if r.budget is not None:
        panels += [lambda ax: _commands(ax, r, colors), lambda ax: _energy(ax, r, colors),
                   lambda ax: _excess(ax, r, colors)]
    rows = -(-len(panels) // 3)
    fig = Figure(figsize=(15, 4.2 * rows), layout="constrained")
    fig.suptitle(f"{r.setup.spec}: law {r.setup.law}, scenario {r.setup.scenario}, "
                 + (f"{r.setup.rate:g} Hz hold" if r.setup.rate > 0 else "continuous control")
                 + f", plant {r.setup.plant}")
    for i, draw in enumerate(panels):
        if draw is None:
            if task.planar:
                _planar_arm(fig.add_subplot(rows, 3, i + 1), r, colors)
            else:
                _path(fig.add_subplot(rows, 3, i + 1, projection="3d"), r, colors)
        else:
            draw(fig.add_subplot(rows, 3, i + 1))
    if r.deviation is None:
        fig.text(0.5, 0.01, "no target model (no M in the spec)", ha="center")
    fig.savefig(path, dpi=90)
    return path

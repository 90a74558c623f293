"""A trajectory given as samples: the desired motion X0(t), optionally V0(t), an external
force f_ext(t) on the end-point and the spec's commands c(t), from a CSV file
(:func:`read_trajectory`) or from arrays (:class:`Trajectory`), and :class:`Sampled`, its
interpolation (the interface of :class:`~impgen.sim.scenario.Move`). Base frame, SI units,
task rows (docs/simulate.md).

Interpolation is linear in t for positions, a planar angle, V0, f_ext and the commands, and
slerp for the quaternion of a pose (consecutive samples aligned to one hemisphere); before
the first sample and after the last, the first and last sample hold. Without V0 columns
V0 = 0; a command without a column keeps the run's value.
"""

import csv
from dataclasses import dataclass, replace

import casadi as cs
import numpy as np

from ..contracts import Task
from ..errors import ImpgenError
from ..arm.geometry import quaternion_matrix, rot_z, slerp
from ..law.task import QUAT_TOL
from ..spec.commands import outside
from .taskspace import coords, forces, velocities

__all__ = ["Trajectory", "Sampled", "columns", "read_trajectory"]


def columns(task):
    """(X0, V0, f_ext) column names of a trajectory for ``task``, besides ``t``."""
    return coords(task), velocities(task), forces(task)


@dataclass(frozen=True)
class Trajectory:
    """Samples of the commanded motion, base frame, SI.

    ``t`` (N,) s, strictly increasing; ``x0`` (N, task.nx): X0 as the C takes it (for pose,
    position then the unit quaternion w, x, y, z); ``v0`` (N, m) m/s and rad/s, or None for
    V0 = 0; ``f_ext`` (N, m) N and N·m, an external wrench on the end-point (task rows,
    added to the environment's F_int), or None; ``commands`` {name: (N,)} the requested
    values of some of the spec's commands {c}, or None. ``source`` names it in messages.
    """

    t: np.ndarray
    x0: np.ndarray
    v0: np.ndarray = None
    f_ext: np.ndarray = None
    source: str = "trajectory"
    commands: dict = None

    @property
    def end(self):
        """Time of the last sample (s)."""
        return float(np.asarray(self.t, dtype=float)[-1])

    def checked(self, task, where=None, declared=()):
        """This trajectory validated for ``task`` and the spec's ``declared`` commands
        (:class:`~impgen.spec.description.Command`: each given one declared, every value
        within its range), as float arrays, quaternions normalised and each aligned to the
        previous one's hemisphere. ``where(i)`` names sample i in messages (default:
        ``source, sample i``)."""
        where = where or (lambda i: f"{self.source}, sample {i}")
        m, nx = task.m, task.nx
        t = np.asarray(self.t, dtype=float).reshape(-1)
        if t.size == 0:
            raise ImpgenError(f"{self.source}: no samples")
        arrays = {"t": t[:, None]}
        for key, width in (("x0", nx), ("v0", m), ("f_ext", m)):
            value = getattr(self, key)
            if value is None:
                continue
            value = np.asarray(value, dtype=float)
            if value.ndim == 1 and width == 1:
                value = value[:, None]
            if value.shape != (t.size, width):
                raise ImpgenError(f"{self.source}: {key} must be {t.size}x{width} (a row of "
                                  f"{width} per sample, task {task}); got shape "
                                  f"{value.shape}")
            arrays[key] = value
        for key, value in arrays.items():
            bad = np.argwhere(~np.isfinite(value))
            if bad.size:
                i, j = bad[0]
                raise ImpgenError(f"{where(i)}: {key} value {value[i, j]} is not finite")
        for i in range(1, t.size):
            if not t[i] > t[i - 1]:
                raise ImpgenError(f"{where(i)}: t = {t[i]:g} s is not after the previous "
                                  f"sample's {t[i - 1]:g} s (times must increase strictly)")
        x0 = arrays["x0"].copy()
        if task is Task.POSE:
            for i in range(t.size):
                norm = np.linalg.norm(x0[i, 3:])
                if abs(norm - 1.0) > QUAT_TOL:
                    raise ImpgenError(f"{where(i)}: the quaternion (qw, qx, qy, qz) has norm "
                                      f"{norm:.6g}; it must be a unit quaternion (within "
                                      f"{QUAT_TOL:g})")
                x0[i, 3:] /= norm
                if i and x0[i, 3:] @ x0[i - 1, 3:] < 0:  # the same rotation, nearer
                    x0[i, 3:] = -x0[i, 3:]
        return replace(self, t=t, x0=x0, v0=arrays.get("v0"), f_ext=arrays.get("f_ext"),
                       commands=self._commands(t.size, where, declared))

    def _commands(self, count, where, declared):
        """The checked ``commands`` {name: (count,) floats}, or None when none is given."""
        if not self.commands:
            return None
        known = {c.name: c for c in declared}
        out = {}
        for name, values in self.commands.items():
            if name not in known:
                raise ImpgenError(f"{self.source}: the spec declares no command {name!r} "
                                  f"(commands: {', '.join(known) or 'none'})")
            values = np.asarray(values, dtype=float).reshape(-1)
            if values.size != count:
                raise ImpgenError(f"{self.source}: command {name} needs {count} values (one "
                                  f"per sample), got {values.size}")
            for i, v in enumerate(values):
                if outside(known[name], v):
                    raise ImpgenError(f"{where(i)}: {outside(known[name], v)}")
            out[name] = values
        return out


class Sampled:
    """X0(t), V0(t) of a checked :class:`Trajectory` for ``task``, starting from the tool
    pose (p (3,), r (3×3)): the coordinates a planar task does not command (z, and the
    orientation of ``planar``) stay at the start's. Also the CasADi expression of f_ext(t).
    """

    def __init__(self, task, trajectory, p, r):
        self.task, self.traj = task, trajectory
        self.p, self.r = np.asarray(p, float), np.asarray(r, float)

    def _segment(self, t):
        """(i, s): t lies a fraction s in [0, 1) along samples i, i + 1; (N − 1, 0) from the
        last sample on, (0, 0) before the first."""
        times = self.traj.t
        if t <= times[0]:
            return 0, 0.0
        if t >= times[-1]:
            return len(times) - 1, 0.0
        i = int(np.searchsorted(times, t, side="right")) - 1
        return i, (t - times[i]) / (times[i + 1] - times[i])

    @staticmethod
    def _lerp(rows, i, s):
        return rows[i] + s * (rows[i + 1] - rows[i]) if s else rows[i].copy()

    def x0(self, t):
        """X0 as the C takes it (task.nx,): linear between samples, slerp for a pose's
        quaternion; a planar angle as given (not wrapped)."""
        i, s = self._segment(t)
        x0 = self.traj.x0
        if self.task is not Task.POSE:
            return self._lerp(x0, i, s)
        out = self._lerp(x0[:, :3], i, s)
        quat = slerp(x0[i, 3:], x0[i + 1, 3:], s) if s else x0[i, 3:].copy()
        return np.concatenate([out, quat])

    def pose(self, t):
        """Commanded position (3,) and orientation (3×3) at time t."""
        x = self.x0(t)
        task, lin = self.task, self.task.linear
        p = self.p.copy()
        p[:lin] = x[:lin]
        if task is Task.POSE:
            return p, quaternion_matrix(x[3:])
        if task.angular:
            return p, rot_z(x[lin])
        return p, self.r

    def v0(self, t):
        """V0 (task.m,): linear between samples, or 0 without V0 columns."""
        if self.traj.v0 is None:
            return np.zeros(self.task.m)
        i, s = self._segment(t)
        return self._lerp(self.traj.v0, i, s)

    def commands(self, t):
        """{name: value} of the commands the trajectory gives, at t: linear between samples
        (so within the range of its samples), held outside them; {} without command
        columns."""
        given = self.traj.commands or {}
        if not given:
            return {}
        i, s = self._segment(t)
        return {name: float(self._lerp(v, i, s)) for name, v in given.items()}

    def f_ext(self, t):
        """f_ext(t) (m, 1) for a ``casadi.SX`` t: a linear interpolant, held outside the
        samples; zero without f_ext columns."""
        m, f = self.task.m, self.traj.f_ext
        if f is None:
            return cs.SX.zeros(m, 1)
        times = self.traj.t
        if len(times) == 1:
            return cs.DM(f[0])
        table = cs.interpolant("f_ext", "linear", [times], f.ravel())  # row-major: m per t
        return table(cs.fmin(cs.fmax(t, times[0]), times[-1]))

    def describe(self):
        """One line for the run's summary: the source, the samples, what is given."""
        traj = self.traj
        span = (f"{len(traj.t)} samples over [{traj.t[0]:g}, {traj.t[-1]:g}] s"
                if len(traj.t) > 1 else f"one sample at {traj.t[0]:g} s")
        return (f"X0 from {traj.source} ({span}), V0 "
                + ("given" if traj.v0 is not None else "zero")
                + (", f_ext given" if traj.f_ext is not None else "")
                + (f", commands {', '.join(traj.commands)} given" if traj.commands else ""))


def _number(text, path, line, name):
    try:
        value = float(text)
    except ValueError:
        raise ImpgenError(f"{path}:{line}: column {name}: {text.strip()!r} is not a "
                          "number") from None
    if not np.isfinite(value):
        raise ImpgenError(f"{path}:{line}: column {name}: {text.strip()} is not finite")
    return value


def _header(names, path, line, task, commands):
    """Column indices of t, X0 and (or None) V0 and f_ext in the header ``names``, and
    {command name: index} of the ``commands`` (names) it gives."""
    x0, v0, f = columns(task)
    known = ("t",) + x0 + v0 + f
    commands = tuple(c for c in commands if c not in known)  # a task column wins
    seen = set()
    for name in names:
        if name in seen:
            raise ImpgenError(f"{path}:{line}: column {name!r} appears twice")
        seen.add(name)
        if name not in known + commands:
            also = f", and the commands {', '.join(commands)}" if commands else ""
            raise ImpgenError(f"{path}:{line}: unknown column {name!r} for a {task} task; "
                              f"the columns are t, {', '.join(x0)} (X0), optionally "
                              f"{', '.join(v0)} (V0) and {', '.join(f)} (f_ext){also}")
    missing = [c for c in ("t",) + x0 if c not in seen]
    if missing:
        raise ImpgenError(f"{path}:{line}: missing column{'s' if len(missing) > 1 else ''} "
                          f"{', '.join(missing)} (a {task} trajectory needs t, "
                          f"{', '.join(x0)})")
    groups = []
    for group, what in ((v0, "V0"), (f, "f_ext")):
        given = [c for c in group if c in seen]
        if given and len(given) < len(group):
            raise ImpgenError(f"{path}:{line}: {what} needs all of {', '.join(group)}, or "
                              f"none (got {', '.join(given)})")
        groups.append([names.index(c) for c in group] if given else None)
    given = {c: names.index(c) for c in commands if c in seen}
    return names.index("t"), [names.index(c) for c in x0], groups[0], groups[1], given


def read_trajectory(path, task, declared=()):
    """The :class:`Trajectory` in the CSV file ``path`` for ``task`` and the spec's
    ``declared`` commands: a header row of column names (docs/simulate.md: ``t``, the X0
    columns, optionally V0's, f_ext's and one per command, any order), then one row of
    numbers per sample; blank lines and lines starting with ``#`` are skipped. Every
    problem, a command value outside its range too, is an :class:`ImpgenError` naming the
    file and line."""
    path = str(path)
    header, rows, lines = None, [], []
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh, skipinitialspace=True)
        for cells in reader:
            line = reader.line_num
            cells = [c.strip() for c in cells]
            if not any(cells) or cells[0].startswith("#"):
                continue
            if header is None:
                header = (line, _header(cells, path, line, task,
                                        tuple(c.name for c in declared)), cells)
                continue
            if len(cells) != len(header[2]):
                raise ImpgenError(f"{path}:{line}: {len(cells)} value"
                                  f"{'' if len(cells) == 1 else 's'}, but the header (line "
                                  f"{header[0]}) has {len(header[2])} columns")
            rows.append(cells)
            lines.append(line)
    if header is None:
        raise ImpgenError(f"{path}: empty; expected a header row (t, "
                          f"{', '.join(columns(task)[0])}, ...) and one row per sample")
    if not rows:
        raise ImpgenError(f"{path}:{header[0]}: a header but no samples")
    values = np.array([[_number(c, path, line, n) for c, n in zip(r, header[2])]
                       for r, line in zip(rows, lines)])
    it, ix, iv, i_f, ic = header[1]
    traj = Trajectory(values[:, it], values[:, ix], None if iv is None else values[:, iv],
                      None if i_f is None else values[:, i_f], source=path,
                      commands={name: values[:, j] for name, j in ic.items()} or None)
    return traj.checked(task, where=lambda i: f"{path}:{lines[i]}", declared=declared)

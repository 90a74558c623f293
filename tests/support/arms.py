"""Random arms for tests, one generator: :func:`random_spec` draws a spec (a dict, written
as YAML by :func:`write_spec`) with random geometry, inertias, joint types and placements
(URDF-style origin and axis, and both DH conventions) for every task kind; :func:`random_model`
is the :class:`~impgen.arm.model.Model` of such a spec. Planar tasks get planar arms (joint
frames turned about z only, offsets, centres of mass and prismatic axes in the xy plane,
revolute axes along z), so that the planar task coordinates are exact. Also random states,
gains and targets. SI units throughout."""

import numpy as np
import yaml

from impgen.arm import model as model_mod
from impgen.spec import read as spec_mod
from impgen.verify import reference

TASK_M = {"planar": 2, "planar_pose": 3, "position": 3, "pose": 6}
PRISMATIC_PROBABILITY = 0.2
MASSLESS_PROBABILITY = 0.3


def _inertia(rng):
    """A physically valid inertia tensor (kg·m²): principal moments a, b, c obeying the
    triangle rule (c between |a − b| and a + b), in a frame turned by random rpy."""
    a, b = rng.uniform(0.005, 0.05, 2)
    c = rng.uniform(abs(a - b), a + b)
    rpy = [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]
    return {"ixx": float(a), "iyy": float(b), "izz": float(c)}, rpy


def random_spec(rng, n, task, name="rand", gravity=True, friction=True, laws=None,
                runtime=(), null_space=None, kinds=None, massless_some=False):
    """A spec dict for an n-joint arm with task ``task``.

    Joints revolute, or prismatic with probability 0.2 (``kinds``, a string such as
    ``"RPR"``, fixes them). Placements: planar, 0.1–0.5 m along x, ±0.1 m along y, turned
    by ±1 rad about z; otherwise a third each an origin (±0.4 m per axis, random rpy, a
    random unit axis), classic DH or modified DH (a ±0.4 m, d ±0.3 m, alpha and theta
    ±π). Masses 0.5–3 kg, centres of mass ±0.2 m per axis, valid inertia tensors; viscous
    0–0.5, Coulomb 0–0.5, eps 0.05–0.5 friction (none if not ``friction``); gravity
    (0, −9.81, 0) m/s² for planar tasks, else normal with σ = 4 m/s² per axis (zero if not
    ``gravity``). ``massless_some`` makes about 30 % of the links other than the last
    massless (mass 0, no inertia). ``runtime``, ``laws`` and ``null_space`` go into the
    spec as given.
    """
    planar = task in ("planar", "planar_pose")
    joints = []
    for i in range(n):
        prismatic = (rng.random() < PRISMATIC_PROBABILITY if kinds is None
                     else {"R": False, "P": True}[kinds[i]])
        joint = {"name": f"j{i}", "type": "prismatic" if prismatic else "revolute"}
        if planar:
            xyz = [float(rng.uniform(0.1, 0.5)), float(rng.uniform(-0.1, 0.1)), 0.0]
            joint["origin"] = {"xyz": xyz, "rpy": [0.0, 0.0, float(rng.uniform(-1, 1))]}
            if prismatic:
                ang = rng.uniform(0, 2 * np.pi)
                joint["axis"] = [float(np.cos(ang)), float(np.sin(ang)), 0.0]
            else:
                joint["axis"] = [0, 0, 1]
        else:
            kind = rng.integers(3)
            if kind == 0:
                joint["origin"] = {"xyz": [float(x) for x in rng.uniform(-0.4, 0.4, 3)],
                                   "rpy": [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]}
                axis = rng.normal(size=3)
                joint["axis"] = [float(x) for x in axis / np.linalg.norm(axis)]
            else:
                joint["dh"] = {"convention": "classic" if kind == 1 else "modified",
                               "a": float(rng.uniform(-0.4, 0.4)),
                               "alpha": float(rng.uniform(-np.pi, np.pi)),
                               "d": float(rng.uniform(-0.3, 0.3)),
                               "theta": float(rng.uniform(-np.pi, np.pi))}
        inertia, rpy = _inertia(rng)
        com = [float(x) for x in rng.uniform(-0.2, 0.2, 3)]
        if planar:
            com[2] = 0.0
        joint["link"] = {"mass": float(rng.uniform(0.5, 3.0)), "com": com,
                         "inertia": inertia, "rpy": rpy}
        if massless_some and i < n - 1 and rng.random() < MASSLESS_PROBABILITY:
            joint["link"] = {"mass": 0.0, "com": com}
        if friction:
            joint["friction"] = {"viscous": float(rng.uniform(0, 0.5)),
                                 "coulomb": float(rng.uniform(0, 0.5)),
                                 "eps": float(rng.uniform(0.05, 0.5))}
        joints.append(joint)
    m = TASK_M[task]
    g = [0.0, -9.81, 0.0] if planar else [float(x) for x in rng.normal(size=3) * 4]
    A = rng.normal(size=(m, m))
    spec = {
        "name": name,
        "gravity": g if gravity else [0.0, 0.0, 0.0],
        "joints": joints,
        "tool": {"xyz": [float(rng.uniform(0.05, 0.3)), 0.0, 0.0] if planar else
                 [float(x) for x in rng.uniform(-0.2, 0.2, 3)],
                 "rpy": [0.0, 0.0, float(rng.uniform(-1, 1))] if planar else
                 [float(x) for x in rng.uniform(-1, 1, 3)]},
        "task": task,
        "impedance": {
            "M": [[float(x) for x in row] for row in (A @ A.T + m * np.eye(m))],
            "B": [float(x) for x in rng.uniform(1, 30, m)],
            "K": float(rng.uniform(50, 500)),
        },
    }
    if runtime:
        spec["impedance"]["runtime"] = list(runtime)
    if laws:
        spec["laws"] = list(laws)
    if null_space:
        spec["null_space"] = null_space
    return spec


def write_spec(path, spec):
    """Write the spec dict ``spec`` as YAML to ``path``; returns ``path``."""
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def model_of(spec):
    """The :class:`~impgen.arm.model.Model` of the spec dict ``spec`` (read as impgen reads
    a spec file)."""
    return model_mod.build(spec_mod.loads(yaml.safe_dump(spec, sort_keys=False),
                                          f"{spec['name']}.yaml"))


def random_arm(rng, n, task, name="rand", **options):
    """(spec dict, Model) of :func:`random_spec` ``(rng, n, task, name, **options)``,
    redrawn until J(q) has full rank at a random q (mixed DH conventions can put two joint
    axes on one line, parallel prismatic joints keep J's rank down: such arms are singular
    everywhere) and, with ``massless_some``, until I(q) is positive definite at another."""
    while True:
        spec = random_spec(rng, n, task, name=name, **options)
        model = model_of(spec)
        if options.get("massless_some"):
            inertia = reference.mass_matrix(model, rng.uniform(-np.pi, np.pi, n))
            eig = np.linalg.eigvalsh(inertia)
            if eig[0] <= 1e-6 * eig[-1]:
                continue
        sv = np.linalg.svd(reference.jacobian(model, rng.uniform(-np.pi, np.pi, n)),
                           compute_uv=False)
        if sv[-1] > 1e-3 * sv[0]:
            return spec, model


def random_model(rng, n, task, **options):
    """The Model of :func:`random_arm` ``(rng, n, task, **options)``, named rand<n>_<task>."""
    return random_arm(rng, n, task, name=f"rand{n}_{task}", **options)[1]


def state(rng, n):
    """(q, qd): q in [−π, π], qd in [−2, 2] (rad or m, per s)."""
    return rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)


def states(rng, n, count=5):
    """``count`` random states (q, qd) of :func:`state`."""
    return [state(rng, n) for _ in range(count)]


def random_state(rng, n):
    """(q, qd, qdd): (q, qd) of :func:`state`, qdd in [−5, 5] (rad or m per s²)."""
    return (*state(rng, n), rng.uniform(-5.0, 5.0, n))


def random_gains(rng, m):
    """Run-time (M, B, K): SPD, PSD, SPD m×m matrices."""
    A, C, D = (rng.normal(size=(m, m)) for _ in range(3))
    return A @ A.T + m * np.eye(m), C @ C.T, 100 * (D @ D.T + m * np.eye(m))


def random_x0(rng, task, x):
    """A desired X0 near the current task coordinates ``x`` (7 for pose)."""
    x0 = np.array(x, dtype=float) + rng.normal(scale=0.05, size=len(x))
    if task == "pose":
        x0[3:] /= np.linalg.norm(x0[3:])
    return x0

"""Random arm specs (YAML text) for tests: random geometry, inertias, joint types and
placements (URDF-style and both DH conventions), for every task kind."""

import numpy as np
import yaml

TASK_M = {"planar": 2, "planar_pose": 3, "position": 3, "pose": 6}


def _inertia(rng):
    """A physically valid inertia tensor: principal moments obeying the triangle rule."""
    a, b = rng.uniform(0.005, 0.05, 2)
    c = rng.uniform(abs(a - b), a + b)
    return {"ixx": float(a), "iyy": float(b), "izz": float(c)}, [float(x) for x in rng.uniform(-np.pi, np.pi, 3)]


def random_spec(rng, n, task, name="rand", gravity=True, friction=True, laws=None,
                runtime=(), null_space=None):
    """A spec dict for an n-joint arm with task ``task``; planar tasks get planar arms."""
    planar = task in ("planar", "planar_pose")
    joints = []
    for i in range(n):
        prismatic = rng.random() < 0.2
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
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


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

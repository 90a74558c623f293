"""The sim package's small parts without a compiler: the one rotation module against the
reference's own code, the task-space helpers, and the integrator's order, stability and
choice of method.

Tolerances: rotations agree to 1e-12 (a few roundings of O(1) numbers); convergence orders
are read from errors at h and h/2, 2^p within 10 %; the stiff test needs |y| to decay."""

import numpy as np
import pytest

from impgen.arm import geometry
from impgen.verify import reference
from impgen.contracts import Task
from impgen.sim import integrate
from impgen.sim.taskspace import axes, coords, difference, forces, lift


def rotations(count=20, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield geometry.expm(rng.normal(size=3) * rng.uniform(0, 3))


def test_quaternion_and_rotvec_match_reference():
    for r in rotations():
        assert np.allclose(geometry.quaternion(r), reference.quat_from_rot(r), atol=1e-12)
        assert np.allclose(geometry.expm(geometry.rotvec(r)), r, atol=1e-12)


def test_wrap_range():
    a = np.array([-3 * np.pi, -np.pi, 0.0, np.pi, 2.5 * np.pi])
    w = geometry.wrap(a)
    assert np.all(w > -np.pi - 1e-15) and np.all(w <= np.pi)
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))


@pytest.mark.parametrize("task", list(Task))
def test_taskspace_tables(task):
    P = lift(task)
    assert P.shape == (6, task.m) and np.array_equal(P.T @ P, np.eye(task.m))
    assert len(axes(task)) == len(forces(task)) == task.m and len(coords(task)) == task.nx
    r = geometry.rot_z(0.3) if task.planar else geometry.expm([0.1, -0.2, 0.3])
    p = np.array([0.1, 0.2, 0.3])
    assert np.allclose(difference(task, p + 0.01, r, p, r)[:task.linear], 0.01)
    assert np.allclose(difference(task, p, r, p, r), 0.0)


def _errors(method, hs):
    """Error at t = 1 of y' = A·y, y(0) = (1, 0), A a damped oscillator, per step h."""
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    exact = np.linalg.solve(np.eye(2), np.real(
        np.linalg.eig(A)[1] @ np.diag(np.exp(np.linalg.eig(A)[0]))
        @ np.linalg.solve(np.linalg.eig(A)[1], [1.0, 0.0])))
    out = []
    for h in hs:
        y, steps = np.array([1.0, 0.0]), int(round(1.0 / h))
        for k in range(steps):
            if method == "rk4":
                y = integrate.rk4(lambda t, v: A @ v, k * h, y, h)
            else:  # W from the damping row only: still second order (a W-method)
                J = np.array([[0.0, 0.0], [0.0, -0.4]])
                W = np.eye(2) - h * integrate.ROS_D * J
                y = integrate.ros2(lambda t, v: A @ v, lambda r: np.linalg.solve(W, r),
                                   k * h, y, h)
        out.append(np.linalg.norm(y - exact))
    return out


@pytest.mark.parametrize("method,order", [("rk4", 4), ("ros2", 2)])
def test_order(method, order):
    e1, e2 = _errors(method, [0.02, 0.01])
    assert 2 ** order * 0.9 < e1 / e2 < 2 ** order * 1.1


def test_ros2_damps_a_stiff_relaxation():
    """v' = −λ·v with λ·h = 1e4: RK4 blows up, ros2 with the exact J decays."""
    lam, h = 1e6, 1e-2
    W = 1.0 + h * integrate.ROS_D * lam
    y = np.array([1.0])
    for k in range(10):
        y = integrate.ros2(lambda t, v: -lam * v, lambda r: r / W, k * h, y, h)
    assert abs(y[0]) < 1e-6
    assert abs(integrate.rk4(lambda t, v: -lam * v, 0.0, np.array([1.0]), h)[0]) > 1e6


def test_stepping_choice():
    slow = integrate.stepping(motion=20.0, friction=2.0, rate=1000.0)
    assert slow.method == "rk4" and slow.h == 1e-3 / np.ceil(1e-3 / (0.02 / 20.0) * (1 - 1e-12))
    stiff = integrate.stepping(motion=14.1, friction=3e4, rate=1000.0)
    assert stiff.method == "ros2" and 1e-3 / stiff.h == int(round(1e-3 / stiff.h))
    assert stiff.h <= integrate.PHASE_W / 14.1 and stiff.target_h == 1e-3
    assert integrate.stepping(14.1, 0.0, 0.0).method == "rk4"  # continuous: no friction

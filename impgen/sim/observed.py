"""The momentum observer's estimate against the truth in a closed-loop run: the wrench F
the environment puts on the tool (the scenario's push, a wall's force, a trajectory's
f_ext) and its joint torque Jᵀ·F, beside the stateful step's f_ext and tau_ext, and the same
truth through the observer's own first-order response (gain K_O, the exact discretization of
:mod:`impgen.law.observer`), which the estimate follows up to the discretization and what
the model leaves out. Base frame; F in F_int's units, torques in N·m or N per joint."""

from dataclasses import dataclass

import numpy as np

__all__ = ["Observed", "observed", "summary_lines"]


@dataclass(frozen=True)
class Observed:
    """Per row (rows × n or rows × m): the step's estimates ``tau_ext`` and ``f_ext``, the
    truth ``tau_true`` = Jᵀ·F at the measured q and ``f_true`` = F, and the truth through the
    observer's first-order response, ``tau_lag`` and ``f_lag`` (the least-squares wrench
    of tau_lag); ``gain`` K_O per joint (1/s), ``feed`` whether the step feeds f_ext as
    its F_int."""

    gain: np.ndarray
    feed: bool
    tau_ext: np.ndarray
    f_ext: np.ndarray
    tau_true: np.ndarray
    f_true: np.ndarray
    tau_lag: np.ndarray
    f_lag: np.ndarray


def observed(observer, t, J, tau_ext, f_ext, f):
    """The :class:`Observed` of a run: ``observer`` the spec's (stages.observer), ``t`` the
    tick times (s), ``J`` (rows × m × n) the task Jacobian at the measured q, ``f`` the
    environment's wrench at each tick."""
    n = J.shape[2]
    gain = np.broadcast_to(np.asarray(observer.gain, dtype=float), (n,)).copy()
    tau_true = np.einsum("kmn,km->kn", J, f)
    lag = np.zeros_like(tau_true)
    for k in range(1, len(t)):  # r_k = r_(k-1) + (1 - exp(-K_O dt))·(w_k - r_(k-1))
        a = -np.expm1(-gain * (t[k] - t[k - 1]))
        lag[k] = lag[k - 1] + a * (0.5 * (tau_true[k - 1] + tau_true[k]) - lag[k - 1])
    f_lag = np.array([np.linalg.lstsq(Jk.T, r, rcond=None)[0] for Jk, r in zip(J, lag)])
    return Observed(gain, bool(observer.feed), np.asarray(tau_ext), np.asarray(f_ext),
                    tau_true, np.asarray(f, dtype=float), lag, f_lag)


def _vector(v):
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def _worst(a, b):
    return float(np.max(np.linalg.norm(a - b, axis=1)))


def summary_lines(o, t):
    """The text of :meth:`impgen.sim.result.Result.summary` on the observer."""
    gains = np.unique(o.gain)
    gain = f"{gains[0]:g}" if len(gains) == 1 else ", ".join(f"{g:g}" for g in o.gain)
    out = [f"momentum observer (K_O {gain} 1/s, f_ext "
           f"{'fed as F_int' if o.feed else 'reported, not fed'}): estimate against the "
           "truth, the wrench F on the tool and J'·F"]
    size = np.linalg.norm(o.f_true, axis=1)
    if size.max() == 0.0:
        out.append(f"  no external wrench in this run: |f_ext| up to "
                   f"{np.linalg.norm(o.f_ext, axis=1).max():.3g}, |tau_ext| up to "
                   f"{np.linalg.norm(o.tau_ext, axis=1).max():.3g} (the discretization's "
                   "and the model's)")
    else:
        k = int(np.flatnonzero(size >= size.max() * (1 - 1e-9))[-1])  # its last row
        error = np.linalg.norm(o.f_ext[k] - o.f_true[k]) / size[k]
        out.append(f"  at t = {t[k]:.4g} s (the largest |F|, its last tick): f_ext "
                   f"{_vector(o.f_ext[k])}, F {_vector(o.f_true[k])} "
                   f"(error {100 * error:.3g} % of |F|)")
    out.append(f"  largest error over the run: f_ext {_worst(o.f_ext, o.f_true):.3g}, "
               f"tau_ext {_worst(o.tau_ext, o.tau_true):.3g}; against the truth through the "
               f"first-order response (1/K_O): f_ext {_worst(o.f_ext, o.f_lag):.3g}, tau_ext "
               f"{_worst(o.tau_ext, o.tau_lag):.3g}")
    return out

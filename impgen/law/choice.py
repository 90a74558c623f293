"""The cost policy of the law level: where :mod:`impgen.arm.dynamics` gives several forms of
one quantity, equal in exact arithmetic, the laws use the one with the fewest CasADi
instructions (:func:`impgen.arm.linalg.cheapest`), chosen once per Arm."""

from ..arm import dynamics
from ..arm.linalg import cheapest

__all__ = ["inertia", "mobility"]


def inertia(arm):
    """I(q) (n×n) of ``arm``: the cheaper of the two CRBA forms counted together with the
    geometric Jacobian the second one needs; once per ``arm``, so the laws, the mobility
    and the forward dynamics share it."""
    if "I" not in arm.memo:
        Jg = arm.geometric_jacobian()
        arm.memo["I"] = cheapest(dynamics.crba_forms(arm, Jg), also=[Jg])
    return arm.memo["I"]


def mobility(arm, tau0=None, in_frame=True):
    """(W, w0) of :func:`impgen.arm.dynamics.mobility_forms`, the cheaper form."""
    return cheapest(dynamics.mobility_forms(arm, inertia(arm), tau0, in_frame),
                    also=[arm.J_frame if in_frame else arm.J])

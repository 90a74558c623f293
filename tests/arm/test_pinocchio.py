"""The URDF arms (specs/ur5.yaml, specs/panda.yaml) against Pinocchio, an independent
rigid-body library that reads the same URDF file itself.

Pinocchio builds its model with ``buildModelFromUrdf``; joints off the base–tip chain (the
Panda's fingers) are locked with ``buildReducedModel``, after zeroing their links'
inertias, because impgen leaves links below off-chain movable joints out of the model
(``impgen.spec.urdf``), unless the spec locks them (``lock:``, tests/spec/test_lock.py); gravity is
set to the spec's. At random states (fixed seed) and near
singularities it compares: the tip frame's pose, its LOCAL_WORLD_ALIGNED Jacobian (against
``quantities(model)["J"]`` and ``reference.jacobian``), J̇·qd (Pinocchio's classical
acceleration of the tip frame at qdd = 0), I(q) (CRBA), C + S (``nonLinearEffects``), and
every law of the generated C (through ``impgen.load``) against the law written out in
numpy on Pinocchio's quantities (tests/support/pinref.py, which holds these checks), plus the generated plant functions (mobility,
forward dynamics) and building blocks (I, C + V + S, S, J, J̇·qd) where present.

Tolerance: 1e-9 relative, the error's norm over the norm of Pinocchio's value floored at
one SI unit (as in tests/support/cases.py), so a quantity that is zero in exact arithmetic is
judged against the rounding of its neighbours. Pinocchio and impgen use different
algorithms (spatial-algebra ABA/CRBA/RNEA vs impgen's SX recursions, the reference's
link-by-link sums), so they agree to rounding times the conditioning of the state, up to
1e5 for the states near singularities where the impedance law still solves with J; and a
spec may deliberately differ from the URDF by less: ``snap_angles`` takes an angle
written 1.57079632679 as π/2 (5e-12 away), which Pinocchio does not. 1e-9 leaves room for
that and nothing else. The largest error per quantity and arm is printed at the end (run
with ``-s``).
"""

import pytest

pytest.importorskip("pinocchio")
# building each Pinocchio and CasADi model takes seconds; the committed C is compiled
pytestmark = [pytest.mark.slow, pytest.mark.pinocchio, pytest.mark.cc]

from support.cases import ROOT  # noqa: E402
from support.pinref import ERRORS, PinArm, check_blocks, check_laws, check_quantities  # noqa: E402
from impgen import load  # noqa: E402


@pytest.fixture(scope="module", params=["ur5", "panda"])
def arm(request):
    """The shipped arm with its committed generated C."""
    name = request.param
    return PinArm(ROOT / "specs" / f"{name}.yaml", load(ROOT / "generated" / name))


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    if ERRORS:
        print("\nlargest relative error vs Pinocchio (scale: max(|pinocchio value|, 1 SI unit))")
        for (name, quantity), err in sorted(ERRORS.items()):
            print(f"  {name:6s} {quantity:28s} {err:.2e}")


def test_quantities_match_pinocchio(arm):
    check_quantities(arm)


def test_generated_laws_match_pinocchio(arm):
    check_laws(arm)


def test_generated_blocks_match_pinocchio(arm):
    check_blocks(arm)

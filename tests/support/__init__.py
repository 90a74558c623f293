"""What the tests share and are not tests themselves: random arms and states, the example
and random cases with the tolerance they are judged by, spec variants, compiled arms, and
independent references (the safe hold, multiprecision, Pinocchio). The tests import it as
``support`` (pytest puts tests/, where conftest.py is, on sys.path)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the checkout

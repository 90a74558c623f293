"""Evaluate a ``casadi.Function`` through preallocated buffers (a few µs per call)."""

import casadi as cs
import numpy as np

__all__ = ["Fast"]


class Fast:
    """``Fast(fn)(*args)`` evaluates ``fn`` and returns its outputs as new flat arrays.

    Inputs are copied into fixed arrays; outputs come out column-major, as CasADi stores
    matrices. Sparse outputs are densified first: a buffer holds only the structural
    nonzeros, which would otherwise land out of place.
    """

    def __init__(self, fn):
        if not all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
            args = [cs.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
            fn = cs.Function(fn.name(), args, [cs.densify(o) for o in fn(*args)])
        self._buf, self._eval = fn.buffer()
        self._args = [np.zeros(fn.numel_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.numel_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args):
        for a, v in zip(self._args, args):
            a[:] = v
        self._eval()
        return [r.copy() for r in self._res]

"""The stateful step of a generated folder through ctypes (docs/conventions.md, "The
stateful step"): ``ctl.step_init(q)`` gives a state, ``ctl.step(state, dt, q, qd, ...)``
advances it in place and returns the torque, and :class:`Stepper` holds one state for a
control loop."""

import ctypes

import numpy as np

from . import describe
from ..contracts import Precision, Status
from ..errors import StatusError

__all__ = ["StepFunction", "Stepper"]


class StepFunction:
    """``<name>_step_init`` or ``<name>_step``: shapes checked, numbers in the build's
    ``dtype``; ``call`` returns the status beside the result, calling the object raises
    :class:`~impgen.errors.StatusError` on a non-OK status (its ``outputs`` holds the
    result all the same)."""

    def __init__(self, lib, entry, state, precision=Precision.DOUBLE, arm=None):
        self.dtype = np.dtype(precision.dtype)
        self.__name__ = self.__qualname__ = entry["law"]
        self.__doc__ = describe.docstring(entry, arm or entry["name"], precision)
        self.__signature__ = describe.signature(entry, precision)
        self.name, self.law = entry["name"], entry["law"]
        self.inputs, self.outputs = entry["inputs"], entry["outputs"]
        self.status_codes = {int(k): v for k, v in entry["status_codes"].items()}
        self.fields = {f["name"]: f for f in state["fields"]}
        self.size = state["size"]
        self._sizes = [int(np.prod(a["shape"])) for a in self.inputs]
        self._fn = getattr(lib, self.name)
        self._fn.argtypes = [ctypes.c_void_p] * (len(self.inputs) + len(self.outputs))
        self._fn.restype = ctypes.c_int

    def __get__(self, obj, objtype=None):
        """Itself (a routine to pydoc, as :class:`~impgen.runtime.controller.Function`)."""
        return self

    def __repr__(self):
        return f"<impgen step function {self.name}({', '.join(a['name'] for a in self.inputs)})>"

    def _arrays(self, args, kwargs, names):
        """The input arrays of ``names``, from positional ``args`` then ``kwargs``."""
        if len(args) > len(names):
            raise TypeError(f"{self.name} takes {len(names)} inputs ({', '.join(names)})")
        values = dict(zip(names, args))
        for key, val in kwargs.items():
            if key not in names or key in values:
                raise TypeError(f"{self.name}: unexpected or repeated argument {key!r}")
            values[key] = val
        missing = [k for k in names if k not in values]
        if missing:
            raise TypeError(f"{self.name}: missing {', '.join(missing)}")
        arrays = []
        for spec, size in zip(self.inputs, self._sizes):
            if spec["name"] not in names:
                continue
            arr = np.ascontiguousarray(values[spec["name"]], dtype=self.dtype).ravel()
            if arr.size != size:
                raise ValueError(f"{self.name}: {spec['name']} must have shape "
                                 f"{tuple(spec['shape'])}, got {np.shape(values[spec['name']])}")
            arrays.append(arr)
        return arrays

    def _state(self, state):
        if not (isinstance(state, np.ndarray) and state.dtype == self.dtype
                and state.flags.c_contiguous and state.flags.writeable
                and state.size == self.size):
            raise ValueError(f"{self.name}: the state must be a writable contiguous {self.dtype} "
                             f"array of {self.size} numbers (from step_init)")
        return state

    def call(self, *args, **kwargs):
        """step_init: (state, status); step (state first, updated in place): (tau, status),
        or (tau, tau_ext, f_ext, status) with the momentum observer: its outputs, then the
        status."""
        if self.law == "step_init":
            names = [a["name"] for a in self.inputs]
            arrays = self._arrays(args, kwargs, names)
            out = np.zeros(self.size, dtype=self.dtype)
            status = self._fn(*[a.ctypes.data for a in arrays], out.ctypes.data)
            return out, status
        if not args:
            raise TypeError(f"{self.name}: missing the state")
        state = self._state(args[0])
        names = [a["name"] for a in self.inputs[1:]]
        arrays = self._arrays(args[1:], kwargs, names)
        outs = [np.zeros(int(np.prod(o["shape"])), dtype=self.dtype) for o in self.outputs]
        status = self._fn(state.ctypes.data, *[a.ctypes.data for a in arrays],
                          *[o.ctypes.data for o in outs])
        return (*outs, status)

    def __call__(self, *args, **kwargs):
        *outs, status = self.call(*args, **kwargs)
        out = outs[0] if len(outs) == 1 else tuple(outs)
        if status != Status.OK:
            meaning = self.status_codes.get(status, {"meaning": "unknown status"})["meaning"]
            err = StatusError(self.name, status, meaning)
            err.outputs = list(outs)
            raise err
        return out

    def field(self, state, name):
        """The view of field ``name`` of ``state`` (its shape; writes go to the state)."""
        f = self.fields[name]
        size = int(np.prod(f["shape"]))
        return state[f["offset"]:f["offset"] + size].reshape(f["shape"])


class Stepper:
    """One state of ``controller``'s step for a control loop: set up from ``q`` (and the
    run-time M, B, K of a spec that has them) by step_init, advanced by :meth:`step`.
    ``state`` is the array; ``status`` the last status; ``stepper["tank_energy"]`` (any
    field of the manifest's state.fields) a copy of that field."""

    def __init__(self, controller, q, **gains):
        self.controller = controller
        self._init, self._step = controller.step_init, controller.step
        self.state, self.status = None, None
        self.reset(q, **gains)

    def reset(self, q, **gains):
        """Set the state up again from ``q`` (step_init); returns its status."""
        self.state, self.status = self._init.call(q, **gains)
        return self.status

    def step(self, dt, *args, **kwargs):
        """One tick: (tau, status) for ``dt`` (s) and the law's inputs (q, qd, x0, v0,
        f_int, then c and the run-time M, B, K where the spec has them; no f_int where the
        observer feeds its f_ext), or (tau, tau_ext, f_ext, status) with the observer."""
        *outs, self.status = self._step.call(self.state, np.array([dt], dtype=self.state.dtype),
                                             *args, **kwargs)
        return (*outs, self.status)

    def __getitem__(self, name):
        return self._step.field(self.state, name).copy()

    @property
    def fields(self):
        return tuple(self._step.fields)

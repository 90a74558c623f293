"""Load generated C through ctypes and call it with numpy arrays.

``load(path)`` takes a generated folder (with its ``<name>.json`` manifest), a spec file or
a :class:`~impgen.spec.Spec` already read (compiled first, into a cache folder), builds the shared library if needed (into the cache,
:func:`impgen.runtime.compiler.cache_dir`: a generated folder is only read), and returns a
:class:`Controller` with one method per generated function.
"""

import ctypes
import json
import threading
from pathlib import Path

import numpy as np

from . import describe
from .compiler import cache_dir, compile_shared
from .stepper import StepFunction, Stepper
from ..contracts import Precision, Status
from ..errors import ImpgenError, StatusError

__all__ = ["Controller", "load"]


class Function:
    """One generated C function: checks shapes, calls the C, returns outputs (float64
    arrays for a double build, float32 for a single-precision one: ``dtype``).

    Its ``__doc__`` and ``__signature__`` are its own, from the manifest entry: ``help()``
    and ``inspect.signature`` show its arguments with shapes, units and frames, and its
    statuses (:mod:`impgen.runtime.describe`)."""

    def __init__(self, lib, entry, precision=Precision.DOUBLE, arm=None):
        self.dtype = np.dtype(precision.dtype)
        self.__name__ = self.__qualname__ = entry["law"]
        self.__doc__ = describe.docstring(entry, arm or entry["name"], precision)
        self.__signature__ = describe.signature(entry, precision)
        self.name = entry["name"]
        self.law = entry["law"]
        self.inputs = entry["inputs"]
        self.outputs = entry["outputs"]
        self.status_codes = {int(k): v for k, v in entry["status_codes"].items()}
        self._in_sizes = [int(np.prod(a["shape"])) for a in self.inputs]
        self._local = threading.local()
        self._lens = tuple(self._in_sizes)
        self._out_shapes = [tuple(a["shape"]) for a in self.outputs]
        self._packed = getattr(lib, self.name + "_packed")
        self._packed.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._packed.restype = ctypes.c_int
        self._batch = getattr(lib, self.name + "_batch")
        self._batch.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * (
            len(self.inputs) + len(self.outputs) + 1)
        self._batch.restype = ctypes.c_int

    def __get__(self, obj, objtype=None):
        """Itself: a descriptor that is not a data descriptor, which makes pydoc (``help``)
        document it as a routine, with its signature and docstring."""
        return self

    def __repr__(self):
        return f"<impgen function {self.name}({', '.join(a['name'] for a in self.inputs)})>"

    def _prepare(self, args, kwargs):
        names = [a["name"] for a in self.inputs]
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
        for spec, size in zip(self.inputs, self._in_sizes):
            arr = np.ascontiguousarray(values[spec["name"]], dtype=self.dtype)
            if arr.shape not in (tuple(spec["shape"]), (size,)):
                raise ValueError(f"{self.name}: {spec['name']} must have shape "
                                 f"{tuple(spec['shape'])}, got {arr.shape}")
            arrays.append(arr)
        return arrays

    def _buffers(self):
        """Per-thread input and output buffers and their addresses (calls stay reentrant)."""
        bufs = getattr(self._local, "bufs", None)
        if bufs is None:
            packed = np.zeros(sum(self._in_sizes), dtype=self.dtype)
            out = np.zeros(sum(int(np.prod(s)) for s in self._out_shapes), dtype=self.dtype)
            ends = np.cumsum([int(np.prod(s)) for s in self._out_shapes])
            outs = [out[e - int(np.prod(s)):e].reshape(s) for e, s in zip(ends, self._out_shapes)]
            addrs = (ctypes.c_void_p(packed.ctypes.data), ctypes.c_void_p(out.ctypes.data))
            bufs = self._local.bufs = (packed, outs, addrs)
        return bufs

    def call(self, *args, **kwargs):
        """Evaluate; returns (outputs..., status) without raising on a non-zero status (a
        law's tau is then the safe hold S(q) − D·qd, or zero where q or qd is not finite)."""
        packed, outs, addrs = getattr(self._local, "bufs", None) or self._buffers()
        try:  # fast path: positional inputs of the right lengths (any other mismatch of
            # shape makes concatenate raise, and the checked path below explains it)
            if kwargs or tuple(map(len, args)) != self._lens:
                raise TypeError
            np.concatenate(args, out=packed)
        except (TypeError, ValueError):
            np.concatenate([a.ravel() for a in self._prepare(args, kwargs)], out=packed)
        status = self._packed(*addrs)
        if len(outs) == 1:
            return outs[0].copy(), status
        return (*[o.copy() for o in outs], status)

    def batch(self, *args, **kwargs):
        """Evaluate N states in one C call: each input an (N, size) array (or (N, m, m)).

        Returns (outputs each (N, ...), statuses (N,) int32); never raises on a status.
        """
        names = [a["name"] for a in self.inputs]
        values = dict(zip(names, args), **kwargs)
        arrays = []
        for spec, size in zip(self.inputs, self._in_sizes):
            arr = np.ascontiguousarray(values[spec["name"]], dtype=self.dtype)
            arr = arr.reshape(arr.shape[0], -1) if arr.ndim > 1 else arr.reshape(1, -1)
            if arr.shape[1] != size:
                raise ValueError(f"{self.name}: {spec['name']} needs {size} numbers per state")
            arrays.append(arr)
        count = arrays[0].shape[0]
        if any(a.shape[0] != count for a in arrays):
            raise ValueError(f"{self.name}: every input needs the same number of states")
        outs = [np.zeros((count, *shape), dtype=self.dtype) for shape in self._out_shapes]
        status = np.zeros(count, dtype=np.int32)
        self._batch(count, *[a.ctypes.data for a in arrays], *[o.ctypes.data for o in outs],
                    status.ctypes.data)
        return (*outs, status)

    def __call__(self, *args, **kwargs):
        """Evaluate; returns the output (or a tuple of them); raises StatusError if status != 0,
        with the outputs the C returned (a law's safe hold) in its ``outputs``."""
        *outs, status = self.call(*args, **kwargs)
        if status != Status.OK:
            meaning = self.status_codes.get(status, {"meaning": "unknown status"})["meaning"]
            err = StatusError(self.name, status, meaning)
            err.outputs = outs
            raise err
        return outs[0] if len(outs) == 1 else tuple(outs)


class Controller:
    """A loaded generated folder: ``manifest`` and one :class:`Function` per law and
    function in ``functions``; for a spec with ``stages``, also ``step_init`` and ``step``
    (:class:`~impgen.runtime.stepper.StepFunction`, not in ``functions``: they carry a
    state) and :meth:`stepper`."""

    def __init__(self, folder):
        folder = Path(folder)
        manifests = sorted(folder.glob("*.json"))
        if len(manifests) != 1:
            raise ImpgenError(f"{folder}: expected one <name>.json manifest, found {len(manifests)}")
        self.folder = folder
        self.manifest = json.loads(manifests[0].read_text())
        name = self.manifest["name"]
        self.precision = Precision(self.manifest.get("precision", "double"))
        single = self.precision is Precision.SINGLE
        self.library = compile_shared(folder / f"{name}.c",
                                      extra_flags=("-fno-math-errno",) if single else ())
        self._lib = ctypes.CDLL(str(self.library))
        self.functions = {}
        for entry in self.manifest["functions"]:
            if entry["law"] in ("step", "step_init"):
                fn = StepFunction(self._lib, entry, self.manifest["state"], self.precision,
                                  name)
            else:
                fn = self.functions[entry["law"]] = Function(self._lib, entry,
                                                             self.precision, name)
            setattr(self, fn.law, fn)

    def stepper(self, q, **gains):
        """A :class:`~impgen.runtime.stepper.Stepper` of this spec's step, set up from
        ``q`` (and the run-time M, B, K where the spec has them)."""
        if "state" not in self.manifest:
            raise ImpgenError(f"{self.name} has no stateful step (the spec has no 'stages')")
        return Stepper(self, q, **gains)

    @property
    def name(self):
        return self.manifest["name"]

    def __repr__(self):
        return describe.controller_repr(self.manifest, self.precision, self.folder)


def _generator_id():
    """Hash of impgen's own sources (modules and subpackages, the C templates too): a cached
    compile from another generator is not reused."""
    import hashlib

    package = Path(__file__).resolve().parents[1]  # impgen/, not only impgen/runtime/
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*")):
        if path.suffix in (".py", ".c") and "__pycache__" not in path.parts:
            digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:12]


def load(source, out_dir=None, precision=None):
    """A :class:`Controller` for a generated folder, or for a spec (a spec file's path,
    read once, or a :class:`~impgen.spec.Spec`) compiled first into ``out_dir`` (default:
    a cache folder of its hash) unless a compile of the same spec is there, in
    ``precision`` if given, else the spec's."""
    from ..pipeline import compile_spec, read
    from ..spec import Spec

    if not isinstance(source, Spec) and Path(source).is_dir():
        return Controller(source)
    spec = read(source)
    precision = Precision(precision or spec.precision)
    out = Path(out_dir) if out_dir else (
        cache_dir() / f"{spec.name}-{spec.sha256[:16]}-{precision}-{_generator_id()}")
    manifest = out / f"{spec.name}.json"
    built = json.loads(manifest.read_text()) if manifest.exists() else {}
    if (built.get("spec_sha256"), built.get("precision", "double")) != (spec.sha256,
                                                                        precision.value):
        compile_spec(spec, out, precision=precision)
    return Controller(out)

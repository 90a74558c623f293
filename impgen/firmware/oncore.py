"""A generated folder on an emulated core: its C cross-compiled for the core and each
generated function called with numpy arrays laid out as its manifest says.

A single-precision build must link with no math library (it is refused otherwise); a
double build may call libm (compiler-rt's and zig's). Flags: the toolchain's (``-O2
-fno-math-errno`` among them) and the caller's.
"""

import json
from pathlib import Path

import numpy as np

from ..contracts import Precision
from .emulator import Emulator
from .toolchain import cross_compile

__all__ = ["OnCore"]


class OnCore:
    """The generated functions of ``folder`` built for ``core`` ("m4f" or "m7") into
    ``out_dir``; ``manifest`` the folder's, ``dtype`` its numbers' numpy type."""

    def __init__(self, folder, core, out_dir, flags=()):
        folder = Path(folder)
        (path,) = folder.glob("*.json")
        self.manifest = json.loads(path.read_text())
        name = self.manifest["name"]
        self.precision = Precision(self.manifest.get("precision", "double"))
        self.dtype = np.dtype(self.precision.dtype)
        self.firmware = cross_compile([folder / f"{name}.c"], core, out_dir,
                                      include_dirs=[folder], flags=flags,
                                      allow_libm=self.precision is Precision.DOUBLE,
                                      name=name)
        self.emulator = Emulator(self.firmware)
        self.entries = {e["law"]: e for e in self.manifest["functions"]}

    def call(self, law, values, measure=False, trace=False):
        """Run generated function ``law`` once on ``values`` ({input name: array});
        returns (outputs as flat arrays, status, :class:`~impgen.firmware.Call`);
        ``measure`` and ``trace`` as for :meth:`~impgen.firmware.Emulator.call`."""
        entry = self.entries[law]
        ins = [np.array(values[a["name"]], dtype=self.dtype).ravel() for a in entry["inputs"]]
        outs = [np.zeros(int(np.prod(a["shape"])), dtype=self.dtype) for a in entry["outputs"]]
        call = self.emulator.call(entry["name"], *ins, *outs, result="int", measure=measure,
                                  trace=trace)
        return outs, call.value, call

    def text_bytes(self, law):
        """Bytes of ``law``'s own code (its inlined helpers included, the shared static
        functions it calls, such as the LU kernel, not)."""
        return self.emulator.text_bytes(self.entries[law]["name"])

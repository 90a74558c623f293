"""C99 sources, header, JSON manifest, make fragment, CMake file and C++ layer for a spec's
laws.

impgen emits the C itself from each CasADi Function's instruction list (straight-line code
over a fixed-size local work array): no CasADi runtime, no globals, no allocation, no
unused parameters, and the same spec always gives the same bytes. :mod:`.emit` writes the
straight-line bodies, :mod:`.source`, :mod:`.header`, :mod:`.manifest`, :mod:`.cmake` and
:mod:`.cpp` the files (the last two from the manifest), :mod:`.text` the C text they share
(with the fixed parts as C templates in ``templates/``), :mod:`.provenance` the comments
that name the spec entry a constant is, and :mod:`.step` and :mod:`.stepdoc` the stateful
step's C and its account in the header and the manifest.
"""

import json
from pathlib import Path

from ..paths import replace_files
from .cmake import cmake
from .cpp import cpp_header
from .emit import c_function_body
from .header import header
from .manifest import makefile, manifest
from .source import source

__all__ = ["render", "write", "c_function_body"]


def render(spec, model, laws, step):
    """All generated files of a spec as {file name: text}: its ``laws`` and, with
    ``stages``, the stateful ``step`` around its impedance law
    (:func:`impgen.law.step.build_step`; None without)."""
    c_text, works = source(spec, model, laws, step)
    abi = manifest(spec, model, laws, works, step)
    return {
        f"{spec.name}.h": header(spec, model, laws, works, step),
        f"{spec.name}.c": c_text,
        f"{spec.name}.json": json.dumps(abi, indent=2, ensure_ascii=False) + "\n",
        f"{spec.name}.mk": makefile(spec),
        f"{spec.name}.cmake": cmake(abi),
        f"{spec.name}.hpp": cpp_header(abi),
    }


def write(files, out_dir):
    """Write ``files`` ({name: text}) into ``out_dir``, all or nothing.

    Called once everything is rendered. ``out_dir`` and its missing parents are created
    only now; every file is written to a temporary file in ``out_dir`` first and renamed
    over the old one only when all are written (:func:`impgen.paths.replace_files`). On
    failure the temporaries and the folders this call created are removed, so an earlier
    output is left byte for byte as it was and no empty folder stays behind. Other files in
    ``out_dir`` (a ``.build/``, the user's own) are never touched. Returns the written paths.
    """
    out_dir = Path(out_dir)
    missing = []
    folder = out_dir
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    created = []
    try:
        for folder in reversed(missing):
            folder.mkdir()
            created.append(folder)
        return replace_files({out_dir / name: files[name] for name in sorted(files)})
    except BaseException:
        for folder in reversed(created):
            try:
                folder.rmdir()
            except OSError:
                pass
        raise

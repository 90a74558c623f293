"""Reading what the user wrote: a spec's YAML (:mod:`.read`, the keys; :mod:`.behaviour`, the
impedance M, B, K; :mod:`.expr`, the expression language), a URDF's chain (:mod:`.urdf`,
:mod:`.urdfjoint`), the files themselves (:mod:`.sources`, :mod:`.yamlsrc`, :mod:`.xmlsrc`,
and :mod:`.xacrosrc`, which expands a ``.xacro`` file with what :mod:`.xacroopts` lets
reach it), and the frozen result (:mod:`.description`). Also the tools that read a URDF for the user
(:mod:`.importer`, ``impgen import``; :mod:`.links`, ``impgen links``), the run-time
command values {c} of the tools that call the laws (:mod:`.commands`), the one reader of a
number, diagonal or matrix into a checked m×m (:mod:`.matrix`) and how the checks draw
states, commands and inputs within a spec's ranges (:mod:`.sampling`).

Nothing here builds a symbol: the output is a validated :class:`~.description.Spec`.
"""

from .description import Spec
from .read import load, loads

__all__ = ["Spec", "load", "loads"]

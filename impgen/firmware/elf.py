"""Read the ARM ELF files of a firmware build: objects (their symbols and FPU attributes)
and the linked image (loadable segments, function symbols and their sizes)."""

from dataclasses import dataclass
from pathlib import Path

from elftools.elf.elffile import ELFFile

__all__ = ["ObjectInfo", "Image", "read_object", "read_image"]


@dataclass(frozen=True)
class ObjectInfo:
    """What one compiled object (``.o``) defines, needs and was compiled for.

    ``fp_arch`` is the object's ``Tag_FP_arch`` build attribute (0: no FPU, 6: VFPv4-D16
    as on a Cortex-M4F, 8: FPv5-D16 (ARMv8-D16) as on a Cortex-M7); ``sp_only`` is true
    when ``Tag_ABI_HardFP_use`` restricts it to single precision.
    """

    path: Path
    functions: frozenset
    undefined: frozenset
    fp_arch: int
    sp_only: bool


@dataclass(frozen=True)
class Image:
    """A linked firmware image: ``segments`` [(address, bytes, memory size)] to load,
    ``functions`` {name: (address, size in bytes)} (address without the Thumb bit),
    ``data`` {name: (address, size in bytes)} of its variables and ``symbols``
    {name: address} of every named symbol, the linker script's included."""

    segments: tuple
    functions: dict
    data: dict
    symbols: dict


def _attributes(elf):
    """{tag name: value} of the ELF's ``.ARM.attributes`` section (empty when absent)."""
    section = elf.get_section_by_name(".ARM.attributes")
    if section is None:
        return {}
    return {attr.tag: attr.value
            for sub in section.iter_subsections()
            for subsub in sub.iter_subsubsections()
            for attr in subsub.iter_attributes()}


def read_object(path):
    """The :class:`ObjectInfo` of the relocatable object at ``path``."""
    path = Path(path)
    with open(path, "rb") as f:
        elf = ELFFile(f)
        functions, undefined = set(), set()
        for sym in elf.get_section_by_name(".symtab").iter_symbols():
            if not sym.name or sym["st_info"]["bind"] == "STB_LOCAL":
                continue
            if sym["st_shndx"] == "SHN_UNDEF":
                undefined.add(sym.name)
            elif sym["st_info"]["type"] == "STT_FUNC":
                functions.add(sym.name)
        attrs = _attributes(elf)
    return ObjectInfo(path, frozenset(functions), frozenset(undefined),
                      int(attrs.get("TAG_FP_ARCH", 0)), attrs.get("TAG_ABI_HARDFP_USE") == 1)


def read_image(path):
    """The :class:`Image` of the linked executable at ``path``."""
    with open(path, "rb") as f:
        elf = ELFFile(f)
        segments = tuple((seg["p_vaddr"], seg.data(), seg["p_memsz"])
                         for seg in elf.iter_segments()
                         if seg["p_type"] == "PT_LOAD" and seg["p_memsz"])
        functions, data, symbols = {}, {}, {}
        for sym in elf.get_section_by_name(".symtab").iter_symbols():
            if not sym.name or sym["st_shndx"] == "SHN_UNDEF":
                continue
            address = sym["st_value"]
            if sym["st_info"]["type"] == "STT_FUNC":
                address &= ~1
                functions.setdefault(sym.name, (address, sym["st_size"]))
            elif sym["st_info"]["type"] == "STT_OBJECT":
                data.setdefault(sym.name, (address, sym["st_size"]))
            symbols.setdefault(sym.name, address)
    return Image(segments, functions, data, symbols)

"""Reading and writing SID files: one registry of formats keyed by file suffix.

``read_sid`` and ``write_sid`` pick the format from the file name:

- ``.sid.h5`` / ``.h5``: our native HDF5 form (:mod:`fembs_py.sid.h5`);
- ``.sid_fem`` (any case, e.g. ``.SID_FEM``): the FEMBS ASCII dialect
  (:mod:`fembs_py.sid.sid_fem`).

Format modules are imported only when used, so reading an ASCII file never
imports h5py.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from typing import TYPE_CHECKING

from ..files import check_output_path
from .errors import SIDFormatError

if TYPE_CHECKING:  # pragma: no cover - typing only (the registry imports no numpy)
    from .model import SID

GR_LAYOUTS = ("axis", "mode")


@dataclass(frozen=True)
class SIDFormat:
    """A registered file format.

    Parameters
    ----------
    name
        Short name (``"h5"``, ``"sid_fem"``).
    suffixes
        Lower-case file name endings that select the format.
    module
        Module defining ``read(path)`` and ``write(path, sid, **options)``; a format with
        a choice of Gr/Ge column layouts also ``read_layouts(path, *, gr_layout, ge_layout)``.
    title
        What to call it in a summary (``"HDF5"``); the name if empty.
    default_suffix
        The ending of a default output name (``".sid.h5"``); the first suffix if empty.
    """

    name: str
    suffixes: tuple[str, ...]
    module: str
    title: str = ""
    default_suffix: str = ""

    @property
    def label(self) -> str:
        """:attr:`title`, or the name."""
        return self.title or self.name

    @property
    def output_suffix(self) -> str:
        """:attr:`default_suffix`, or the first suffix."""
        return self.default_suffix or self.suffixes[0]


_FORMATS: list[SIDFormat] = [
    SIDFormat("h5", (".sid.h5", ".h5"), "fembs_py.sid.h5", "HDF5", ".sid.h5"),
    SIDFormat("sid_fem", (".sid_fem",), "fembs_py.sid.sid_fem", "FEMBS ASCII", ".SID_FEM"),
]


def register_format(fmt: SIDFormat) -> None:
    """Add a format; later registrations win over earlier ones for the same suffix."""
    _FORMATS.insert(0, fmt)


def formats() -> tuple[SIDFormat, ...]:
    """The registered formats, one per name (the latest registration of a name wins)."""
    seen: dict[str, SIDFormat] = {}
    for fmt in _FORMATS:
        seen.setdefault(fmt.name, fmt)
    return tuple(seen.values())


def format_named(name: str) -> SIDFormat:
    """The registered format called ``name``; SIDFormatError naming the known ones otherwise."""
    for fmt in formats():
        if fmt.name == name:
            return fmt
    raise SIDFormatError(f"unknown SID format {name!r}; expected one of "
                         f"{', '.join(f.name for f in formats())}")


def format_of(path: str | os.PathLike) -> SIDFormat:
    """The format selected by the name of ``path``.

    Raises
    ------
    SIDFormatError
        If no registered suffix matches.
    """
    name = Path(path).name.lower()
    for fmt in _FORMATS:
        if any(name.endswith(s) for s in fmt.suffixes):
            return fmt
    known = ", ".join(s for f in _FORMATS for s in f.suffixes)
    raise SIDFormatError(f"unknown SID file type; expected a name ending in one of {known}", path)


def read_sid(path: str | os.PathLike, *, gr_layout: str = "auto",
             ge_layout: str | None = None) -> SID:
    """Read a SID file (format from the suffix).

    Parameters
    ----------
    path
        ``.sid.h5``/``.h5`` or ``.sid_fem`` file.
    gr_layout
        Column layout of Gr in an ASCII file: ``"axis"`` (FEMBS, column
        ``(a-1)*nq + k``), ``"mode"`` (column ``(k-1)*3 + a``, used by other
        open writers) or ``"auto"`` (default: the layout for which J/Gr holds,
        FEMBS's if that does not decide; see :mod:`fembs_py.sid.layout`).
    ge_layout
        Column layout of Ge likewise (``"auto"``: decided by Ge/Cr); None
        (default) takes ``gr_layout``. The result is always axis-grouped. HDF5
        files are always axis-grouped and ignore both options.

    Raises
    ------
    SIDFormatError
        The file cannot be read; the message names the file, the line (ASCII)
        or dataset (HDF5) and what was expected.
    OSError
        The file does not exist or cannot be opened.
    """
    return read_sid_layouts(path, gr_layout=gr_layout, ge_layout=ge_layout)[0]


def read_sid_layouts(path: str | os.PathLike, *, gr_layout: str = "auto",
                     ge_layout: str | None = None) -> tuple[SID, tuple]:
    """:func:`read_sid`, and how the Gr and Ge columns were read.

    Returns
    -------
    (SID, choices)
        ``choices`` is ``(LayoutChoice of Gr, LayoutChoice of Ge)`` for an ASCII file
        (:class:`fembs_py.sid.layout.LayoutChoice`) and ``()`` for the HDF5 form,
        which has one layout only.
    """
    from .layout import check_layout_option

    ge_layout = gr_layout if ge_layout is None else ge_layout
    check_layout_option(gr_layout, "gr_layout", path)
    check_layout_option(ge_layout, "ge_layout", path)
    fmt = format_of(path)
    if Path(path).is_dir():
        raise SIDFormatError("is a directory; expected a SID file", path)
    module = importlib.import_module(fmt.module)
    if hasattr(module, "read_layouts"):
        return module.read_layouts(path, gr_layout=gr_layout, ge_layout=ge_layout)
    return module.read(path), ()


def write_sid(path: str | os.PathLike, sid: SID, **options) -> None:
    """Write ``sid`` to ``path`` (format from the suffix), atomically.

    The file is written under a temporary name in the same directory and
    renamed at the end, so a failed write leaves neither a partial file nor
    the temporary one (an existing file at ``path`` stays as it was).

    Parameters
    ----------
    options
        Format options; the ASCII writer takes ``gr_layout="axis"|"mode"``.
    """
    from .model import SID

    if not isinstance(sid, SID):
        raise TypeError(f"write_sid({str(path)!r}, ...): expected a SID, got {type(sid).__name__}")
    fmt = format_of(path)
    importlib.import_module(fmt.module).write(path, sid, **options)


#: HDF5 files start with these eight bytes (no user block in the files these tools write).
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _not_a_sid(path: Path) -> str | None:
    if format_of(path).name != "h5":
        return None
    with open(path, "rb") as fh:
        if fh.read(len(HDF5_SIGNATURE)) != HDF5_SIGNATURE:
            return "is not an HDF5 file"
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if "flexsim_version" in f.attrs:
                return "is a flexsim results file"
    except OSError:
        return "is a damaged HDF5 file"
    return None


def check_sid_output(path: str | os.PathLike, inputs: Mapping[str | os.PathLike, str] | Iterable = ()) -> Path:
    """The output rule (:func:`check_output_path`) for a SID file to write: a known SID
    suffix, not an input, and an existing ``.h5`` there is HDF5 and no results file.

    Raises
    ------
    SIDFormatError
        Unknown suffix.
    OSError
        See :func:`check_output_path`.
    """
    format_of(path)  # the suffix selects the format: an unknown one is refused first
    return check_output_path(path, "SID file", inputs=inputs, existing=_not_a_sid)

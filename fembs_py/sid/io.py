"""Reading and writing SID files: one registry of formats keyed by file suffix.

``read_sid`` and ``write_sid`` pick the format from the file name:

- ``.sid.h5`` / ``.h5``: our native HDF5 form (:mod:`fembs_py.sid.h5`);
- ``.sid_fem`` (any case, e.g. ``.SID_FEM``): the FEMBS ASCII dialect
  (:mod:`fembs_py.sid.sid_fem`).

Format modules are imported only when used, so reading an ASCII file never
imports h5py.
"""

from __future__ import annotations

import contextlib
import fnmatch
import importlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator, Mapping, Sequence

from .errors import SIDFormatError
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
    """

    name: str
    suffixes: tuple[str, ...]
    module: str


_FORMATS: list[SIDFormat] = [
    SIDFormat("h5", (".sid.h5", ".h5"), "fembs_py.sid.h5"),
    SIDFormat("sid_fem", (".sid_fem",), "fembs_py.sid.sid_fem"),
]


def register_format(fmt: SIDFormat) -> None:
    """Add a format; later registrations win over earlier ones for the same suffix."""
    _FORMATS.insert(0, fmt)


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
    if not isinstance(sid, SID):
        raise TypeError(f"write_sid({str(path)!r}, ...): expected a SID, got {type(sid).__name__}")
    fmt = format_of(path)
    importlib.import_module(fmt.module).write(path, sid, **options)


class UnsafeOutputError(OSError):
    """An output path that would destroy something: an input of the command, an existing
    file of another kind, or a name without the expected suffix (an :class:`OSError`, so
    every command line reports it as one line)."""


#: What to call an input of a command in the messages, when the caller gives plain paths.
INPUT_ROLE = "an input of this command"


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def _inside(path: Path, directory: Path) -> bool:
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(directory))
    except ValueError:
        return False
    return True


def _first_existing_ancestor(directory: Path) -> Path:
    probe = directory
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_output_path(path: str | os.PathLike, what: str = "file", *,
                      inputs: Mapping[str | os.PathLike, str] | Iterable[str | os.PathLike] = (),
                      suffixes: Sequence[str] = (), signature: bytes | None = None,
                      existing: Callable[[Path], str | None] | None = None,
                      directory: bool = False, entries: Sequence[str] | None = None,
                      replace: bool = True, make_parents: bool = False) -> Path:
    """Raise a clear :class:`OSError` naming ``path`` if the output cannot or must not go there.

    The one output-path rule of both tools (fembs and flexsim, every command that writes),
    cheap enough to run before any long computation, so that a command never fails at its
    end and never destroys what it reads:

    - ``path`` must not be one of ``inputs`` (nor, for a ``directory`` output that is
      replaced as a whole, a directory that holds one of them);
    - its name must end in one of ``suffixes`` (case-insensitive), if given;
    - an existing ``path`` must be of the output's kind: a directory for a ``directory``
      output (holding only names that match ``entries``, if given), else a file starting
      with ``signature`` (magic bytes) and for which ``existing(path)`` returns None
      (else the reason, e.g. "is a SID file");
    - the directory it goes in must exist (or, with ``make_parents``, be creatable: its
      first existing ancestor is a directory), be a directory, and be writable.

    Parameters
    ----------
    path
        The file (or, with ``directory``, the directory) to write.
    what
        Names the output in the messages (e.g. ``"results file (.h5)"``).
    inputs
        The files the command reads: a mapping ``path -> role`` (``"the model file"``) or
        plain paths (role :data:`INPUT_ROLE`).
    suffixes, signature, existing
        The output's kind, see above.
    directory
        The output is a directory.
    entries
        Glob patterns of the names a directory output holds; an existing directory with
        other entries is of another kind.
    replace
        The directory output is replaced as a whole (else files are written into it).
    make_parents
        The writer creates missing parent directories.

    Raises
    ------
    UnsafeOutputError
        ``path`` is an input, has the wrong suffix, or exists and is of another kind.
    IsADirectoryError, NotADirectoryError, FileNotFoundError, PermissionError
        It cannot be written there (the message says why).
    """
    target = Path(path)
    roles = dict(inputs) if isinstance(inputs, Mapping) else {p: INPUT_ROLE for p in inputs}
    for item, role in roles.items():
        item = Path(item)
        if target.exists() and _same_file(target, item):
            raise UnsafeOutputError(f"{target}: refusing to write the {what} over {role} ({item}); "
                                    "choose another output name")
        if directory and replace and target.is_dir() and item.exists() and _inside(item, target):
            raise UnsafeOutputError(f"{target}: refusing to replace this directory by the {what}: it "
                                    f"holds {role} ({item}); choose another output directory")
    if directory:
        if target.exists() and not target.is_dir():
            raise UnsafeOutputError(f"{target}: exists and is a file; expected the name of a directory "
                                    f"for the {what} (refusing to replace the file)")
        if entries is not None and target.is_dir():
            foreign = sorted(p.name for p in target.iterdir()
                             if not any(fnmatch.fnmatch(p.name, pattern) for pattern in entries))
            if foreign:
                raise UnsafeOutputError(f"{target}: exists and holds files this command does not write "
                                        f"({', '.join(foreign[:3])}{', ...' if len(foreign) > 3 else ''}); "
                                        f"refusing to replace it by the {what} (choose another output "
                                        "directory)")
    elif target.is_dir():
        raise IsADirectoryError(f"{target}: is a directory; expected the name of a {what} to write")
    if suffixes and not target.name.lower().endswith(tuple(s.lower() for s in suffixes)):
        raise UnsafeOutputError(f"{target}: the {what} must have a name ending in "
                                f"{' or '.join(suffixes)}")
    if target.exists() and (signature is not None or existing is not None):
        reason = existing(target) if existing is not None else None
        if reason is None and signature is not None:
            try:
                with open(target, "rb") as fh:
                    head = fh.read(len(signature))
            except OSError as exc:
                raise type(exc)(f"{target}: cannot check the existing file ({exc.strerror})") from None
            if head != signature:
                reason = "is a file of another kind"
        if reason:
            raise UnsafeOutputError(f"{target}: exists and {reason}, not a {what}; refusing to "
                                    "overwrite it (remove it or choose another name)")
    parent = target.parent if str(target.parent) else Path(".")
    probe = _first_existing_ancestor(parent) if make_parents else parent
    if probe.exists() and not probe.is_dir():
        raise NotADirectoryError(f"{target}: cannot write the {what}: {str(probe)!r} is a file, "
                                 "not a directory")
    if not probe.is_dir():
        raise FileNotFoundError(f"{target}: cannot write the {what}: the directory {str(parent)!r} "
                                "does not exist")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(f"{target}: cannot write the {what}: the directory {str(probe)!r} "
                              "is not writable")
    return target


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


def temp_path_beside(path: str | os.PathLike, suffix: str = ".tmp", *, prefix: str | None = None) -> Path:
    """A new, empty file of a unique name in the directory of ``path`` (this process's own).

    The name is ``.<name>.<random><suffix>`` unless ``prefix`` is given.

    Raises
    ------
    OSError
        Naming ``path`` (not the temporary name) if the file cannot be created.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}." if prefix is None else prefix,
                                        suffix=suffix, dir=directory)
    except OSError as exc:  # name the user's file, not the temporary one
        raise type(exc)(f"{target}: cannot write ({exc.strerror or exc})") from None
    os.close(fd)
    return Path(tmp_name)


def publish(tmp: Path, path: str | os.PathLike) -> None:
    """Give the complete temporary file ``tmp`` the usual permissions and rename it onto ``path``."""
    # mkstemp creates the file private (0600); give it the usual permissions.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    On any exception the temporary file is removed and the exception re-raised.
    ``suffix`` ends the temporary name (for writers that pick the format from it).

    Raises
    ------
    OSError
        Before yielding, with a message naming ``path``, if its directory is missing
        or not writable or ``path`` is a directory.
    """
    target = check_output_path(path)
    tmp = temp_path_beside(target, suffix)
    try:
        yield tmp
        publish(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise

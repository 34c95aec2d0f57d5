"""Writing files safely, for both tools: the output-path rule and the atomic write.

:func:`check_output_path` refuses, before any long computation, an output that would
destroy an input or a file of another kind, or that cannot be written; :func:`atomic_output`
(:func:`temp_path_beside` + :func:`publish`) writes under a temporary name beside the
target and renames it on success, so no half-written file is ever left under the target's
name. Standard library only: fembs_py and flexsim both import it (flexsim imports nothing
else of fembs_py but the SID contract).
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterable, Iterator, Mapping, Sequence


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

"""The output of a run: its temporary and lock file names, the output-path rule, the lock that
keeps a second run off the same results file, and signals held while a file is written."""

from __future__ import annotations

import contextlib
import datetime
import glob
import logging
import os
import platform
import signal
import threading
from pathlib import Path

from fembs_py.sid.io import HDF5_SIGNATURE
from flexsim.errors import ResultsError
from .layout import RESULTS_WHAT

log = logging.getLogger(__name__)


def part_path(path: str | os.PathLike) -> Path:
    """``<name>.part``: the temporary name of format 1.0 writers (before unique names).

    Today's writer uses a unique ``<name>.<random>.part`` (:attr:`ResultsWriter.part`);
    :func:`part_files` finds those a killed run left behind.
    """
    path = Path(path)
    return path.with_name(path.name + ".part")


def part_files(path: str | os.PathLike) -> list[Path]:
    """Temporary files of runs on ``path`` (running, or killed before their end)."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    return sorted(p for p in directory.glob(f"{glob.escape(path.name)}.*.part") if p.is_file())


def lock_path(path: str | os.PathLike) -> Path:
    """``<name>.lock``: the lock file of a results file being written."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


def results_file_problem(path: Path) -> str | None:
    """Why the existing ``path`` is not a flexsim results file (None if it is one)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(HDF5_SIGNATURE))
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if head != HDF5_SIGNATURE:
        return "is not an HDF5 file"
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if "flexsim_version" in f.attrs and "time" in f:
                return None
            if "format" in f.attrs or "refmod" in f:
                return "is a SID file"
    except OSError:
        return "is a damaged HDF5 file"
    return "is an HDF5 file not written by flexsim"


def check_output_path(path: str | os.PathLike, what: str, **rule) -> Path:
    """``path`` as a Path if the output may be written there, else a :class:`ResultsError`.

    Checked before any work so that a run or a plot does not fail at its very end (a
    directory given as the file, a directory that does not exist or is read-only) and
    never overwrites one of its inputs. ``rule`` is passed on to the one output-path
    check of both tools, :func:`fembs_py.sid.io.check_output_path` (``inputs``,
    ``suffixes``, ``signature``, ``existing``, ``directory``, ``make_parents``).

    Parameters
    ----------
    path
        The file to write.
    what
        What the file is, for the message (e.g. ``"results file (.h5)"``).
    """
    from fembs_py.sid.io import check_output_path as check_writable  # the one check for both tools

    try:
        return check_writable(path, what, **rule)
    except OSError as exc:
        raise ResultsError(str(exc)) from None


def check_results_output(path: str | os.PathLike, inputs=()) -> Path:
    """The rule for a results file: ends in ``.h5``, is no input, and an existing file
    there is a flexsim results file (a SID or any other file is never overwritten)."""
    return check_output_path(path, RESULTS_WHAT, inputs=inputs, suffixes=(".h5",),
                             existing=results_file_problem)


@contextlib.contextmanager
def held_interrupts():
    """Hold SIGINT and SIGTERM while a file is being written; deliver them afterwards.

    In the main thread only (elsewhere signals cannot arrive in Python code). A signal
    received inside is passed to the handler that was in place, once, on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    saved = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        saved[signum] = signal.signal(signum, lambda s, frame: pending.append(s))
    try:
        yield
    finally:
        for signum, handler in saved.items():
            signal.signal(signum, handler)
        if pending:
            handler = saved[pending[0]]
            if callable(handler):
                handler(pending[0], None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(pending[0])


class OutputLock:
    """Exclusive right of one process to write a results file: ``<name>.lock``.

    The lock file holds the writer's pid, host, start time and temporary file; the lock
    itself is an ``flock`` on it, which the kernel releases when the process ends in
    any way (also SIGKILL), so a lock file left by a killed run is taken over, with a
    warning naming that run's temporary file.

    Parameters
    ----------
    path
        The results file.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.file = lock_path(self.path)
        self._fd: int | None = None
        #: Content of a lock file left by a run that did not end cleanly ("" if none).
        self.previous = ""

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self, part: Path | None = None) -> "OutputLock":
        """Take the lock; a :class:`ResultsError` naming the holder if another run has it.

        Where ``flock`` is not available (no :mod:`fcntl`, or a file system that refuses
        it) a WARNING says the output is not protected and the run goes on.
        """
        try:
            import fcntl
        except ImportError:  # not a POSIX system
            fcntl = None
        for _ in range(100):  # retried only if the holder removed the file between open and lock
            try:
                fd = os.open(self.file, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                raise ResultsError(f"{self.path}: cannot create the lock file {self.file.name} "
                                   f"({exc.strerror})") from None
            try:
                if fcntl is None:
                    raise OSError("no flock on this system")
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _lock_text(fd)
                os.close(fd)
                raise ResultsError(f"{self.path}: another run is writing this results file "
                                   f"({_describe_holder(holder)}); wait for it to end, stop it, "
                                   "or write elsewhere with -o") from None
            except OSError as exc:
                log.warning("%s: cannot lock %s (%s): a second run on this output would not be "
                            "stopped", self.path, self.file.name, exc.strerror or exc)
                self._fd = fd
                self.note(part)
                return self
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.file))
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            self._fd = fd
            self.previous = _lock_text(fd)
            if self.previous:
                _warn_killed_run(self.path, self.previous)
            self.note(part)
            return self
        raise ResultsError(f"{self.path}: cannot take the lock file {self.file.name} (it keeps changing)")

    def note(self, part: Path | None) -> None:
        """Record in the lock file who holds it and the temporary file it writes."""
        if self._fd is None:
            return
        started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        text = f"pid {os.getpid()}\nhost {platform.node()}\nstarted {started}\npart {part or ''}\n"
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, text.encode(), 0)

    def release(self) -> None:
        """Remove the lock file and release the lock (idempotent)."""
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.file)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> "OutputLock":
        return self.acquire() if not self.held else self

    def __exit__(self, *exc) -> None:
        self.release()


def _lock_text(fd: int) -> str:
    try:
        return os.pread(fd, 4096, 0).decode(errors="replace")
    except OSError:
        return ""


def _lock_fields(text: str) -> dict[str, str]:
    return dict(line.split(" ", 1) for line in text.splitlines() if " " in line)


def _describe_holder(text: str) -> str:
    f = _lock_fields(text)
    if "pid" not in f:
        return "its lock file was just created"
    where = f" on {f['host']}" if f.get("host") and f.get("host") != platform.node() else ""
    return f"pid {f['pid']}{where}, started {f.get('started', '?')}"


def _warn_killed_run(path: Path, text: str) -> None:
    f = _lock_fields(text)
    part = Path(f["part"]) if f.get("part") else None
    kept = (f"; its data up to the kill are in {part}" if part is not None and part.is_file()
            else "")
    log.warning("%s: an earlier run (pid %s, started %s) did not end cleanly (killed?)%s",
                path, f.get("pid", "?"), f.get("started", "?"), kept)

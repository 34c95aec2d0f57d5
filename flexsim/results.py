"""Results files (HDF5): an incremental writer and a reader.

Layout (``docs/results-format.md``)::

    /time                          (nt,)        s
    /bodies/<name>/position        (nt, 3)      m, body frame origin in world
    /bodies/<name>/rotation        (nt, 3, 3)   body -> world rotation matrix
    /bodies/<name>/velocity        (nt, 3)      m/s, world
    /bodies/<name>/angular_velocity (nt, 3)     rad/s, world
    /bodies/<name>/q, /qd          (nt, nq)     modal coordinates and rates (flexible bodies)
    /joints/<name>/position, /velocity  (nt, ndof)
    /joints/<name>/reaction        (nt, 6)      [F (N), M (N m)] in frame1 axes
    /forces/<name>/value           (nt, k)
    /signals/<signal string>       (nt,)        every requested signal
    attrs on "/": model_path, model_toml, format_version, created, flexsim_version
    /stats attrs: status, message, t_reached, steps, rejected_steps, newton_iterations,
                  jacobian_evaluations, max_position_drift, max_velocity_drift, cpu_time, integrator

The writer appends one record per output time (a dict ``results path -> array``
from the simulator), buffers them and writes every ``flush_every`` samples into
resizable datasets, so a run that dies keeps what it wrote. It holds the output's
lock (:class:`OutputLock`, ``<name>.lock``) so that a second run on the same file is
refused before it touches anything, writes to a temporary file of its own
(``<name>.<random>.part``) and renames it to ``<name>`` at :meth:`ResultsWriter.close`,
which is called also when the run failed (``status = "failed"``) or was interrupted
(``status = "interrupted"``). SIGINT/SIGTERM arriving while the file is being written
are held until the write is complete, so an interrupted run's file is always readable.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import glob
import logging
import os
import platform
import signal
import threading
from time import monotonic
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fembs_py.sid.io import HDF5_SIGNATURE
from flexsim import __version__
from flexsim.errors import ResultsError

log = logging.getLogger(__name__)

FORMAT_VERSION = "1.0"
#: Longest wall-clock time [s] between flushes, so a slow run that dies keeps recent samples.
FLUSH_SECONDS = 10.0
STATS_FIELDS = ("status", "message", "t_reached", "steps", "rejected_steps", "newton_iterations",
                "jacobian_evaluations", "max_position_drift", "max_velocity_drift", "cpu_time", "integrator")
_INT_STATS = ("steps", "rejected_steps", "newton_iterations", "jacobian_evaluations")
_STR_STATS = ("status", "message", "integrator")
#: Units of the standard per-body datasets.
BODY_UNITS = {"position": "m", "rotation": "-", "velocity": "m/s", "angular_velocity": "rad/s",
              "q": "-", "qd": "1/s"}


#: PNG files start with these eight bytes.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RESULTS_WHAT = "results file (.h5)"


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


def _stats_dict(stats: Any) -> dict[str, Any]:
    if stats is None:
        return {}
    if dataclasses.is_dataclass(stats):
        return {f.name: getattr(stats, f.name) for f in dataclasses.fields(stats)}
    return dict(stats)


class ResultsWriter:
    """Write a results file incrementally.

    Parameters
    ----------
    path
        Final file name (``.h5``); data go to this writer's own temporary file
        :attr:`part` (``<name>.<random>.part`` beside it) until :meth:`close`.
    model
        The :class:`~flexsim.model.spec.ModelSpec` (for the provenance attributes
        and the requested signals), or None.
    flush_every
        Samples buffered in memory between writes to disk (and at most
        :data:`FLUSH_SECONDS` of wall-clock time; the first sample is written at once). Each write costs ~20 ms for a scene's
        ~40 datasets, so 100 took 18 % of the slider crank's run; a failing run writes its
        buffer when it closes, so the buffer size loses nothing.
    lock
        The output's :class:`OutputLock`, already held by the caller (who releases it);
        default: the writer takes it here and releases it at :meth:`close`.
    inputs
        Files the run reads (``path -> role``), which the output must not be.

    Raises
    ------
    ResultsError
        Before creating anything: the output may not be written there
        (:func:`check_results_output`), or another run holds its lock.

    Notes
    -----
    The first record fixes the set of datasets and their per-sample shapes;
    later records must have the same keys and shapes.
    """

    def __init__(self, path: str | os.PathLike, model=None, *, flush_every: int = 1000,
                 lock: OutputLock | None = None, inputs=()):
        import h5py

        self.path = Path(path)
        self.flush_every = max(1, int(flush_every))
        self.signals = tuple(model.outputs.signals) if model is not None else ()
        self._own = self.signals  # signals this writer computes (fixed at the first record)
        self._units = _joint_units(model)
        self._shapes: dict[str, tuple[int, ...]] | None = None
        # Buffered samples: their times and one row per sample of ``_buf`` (every dataset's
        # entries side by side, columns of :attr:`_cols`); a sample counts once ``_n`` includes it,
        # so an append that fails half-way leaves no trace.
        self._times: list[float] = []
        self._buf = np.zeros((0, 0))
        self._n = 0
        self._raw_keys: tuple = ()
        self._cols: list[tuple[str, int, int, tuple[int, ...]]] = []
        self._col_shapes: tuple[tuple[int, ...], ...] = ()
        self._width = 0  # entries of the record's own datasets in a buffer row
        self._own_cols: list[tuple[object, int, int]] = []
        self._written = 0
        self._t_written = -np.inf
        self._closed = False
        self._flushed_at = monotonic()
        check_results_output(self.path, inputs)
        self._own_lock = lock is None
        self.lock = OutputLock(self.path).acquire() if lock is None else lock
        from fembs_py.sid.io import temp_path_beside

        try:
            self.part = temp_path_beside(self.path, ".part", prefix=f"{self.path.name}.")
            self.lock.note(self.part)
            with held_interrupts():
                self._file = h5py.File(self.part, "w")
                root = self._file.attrs
                root["model_path"] = "" if model is None else str(model.path)
                root["model_toml"] = "" if model is None else model.text
                root["format_version"] = FORMAT_VERSION
                root["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
                root["flexsim_version"] = __version__
                self._file.create_group("stats").attrs["status"] = "running"
                self._file.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=(1024,))
                self._file["time"].attrs["unit"] = "s"
                self._file.flush()
        except BaseException as exc:
            if getattr(self, "part", None) is not None:
                with contextlib.suppress(OSError):
                    self.part.unlink()
            if self._own_lock:
                self.lock.release()
            if isinstance(exc, OSError):
                raise ResultsError(f"{self.path}: cannot create the results file ({exc})") from None
            raise

    # ------------------------------------------------------------------ writing
    @property
    def t_last(self) -> float:
        """Time [s] of the last appended sample (``-inf`` before the first)."""
        return self._times[self._n - 1] if self._n else self._t_written

    @property
    def samples(self) -> int:
        """Number of samples appended so far."""
        return self._written + self._n

    def append(self, t: float, record: Mapping[str, Any]) -> None:
        """Append the sample at time ``t`` [s]; ``record`` maps results paths to arrays."""
        if self._closed:
            raise ResultsError(f"{self.path}: the writer is closed")
        t = float(t)
        t_last = self.t_last
        if not t > t_last:
            raise ResultsError(f"{self.part}: sample time {t!r} s is not after the previous {t_last!r} s")
        if self._shapes is None:
            values = _normalized(record)
            with held_interrupts():
                self._start(values)
            self._raw_keys = tuple(record)
        if tuple(record) == self._raw_keys:  # the simulator's records: same keys, same order
            items = list(record.values())
        else:
            values = _normalized(record)
            if set(values) != set(self._shapes):
                missing = sorted(set(self._shapes) - set(values))
                extra = sorted(set(values) - set(self._shapes))
                raise ResultsError(f"{self.part}: record at t = {t:.6g} s differs from the first one "
                                   f"(missing {missing}, new {extra})")
            items = [values[key] for key, _, _, _ in self._cols]
        n = self._n
        if n == len(self._buf):
            self._buf = np.concatenate([self._buf, np.zeros_like(self._buf)]) if n else \
                np.zeros((min(self.flush_every, 256), self._buf.shape[1]))
        row = self._buf[n]
        # arrays and floats (the simulator's records) without np.shape: it costs ~1 us each
        shapes = tuple([v.shape if type(v) is np.ndarray else () if type(v) is float else np.shape(v)
                        for v in items])
        if shapes != self._col_shapes:  # name the first wrong dataset
            for (key, _, _, shape), value in zip(self._cols, items):
                if np.shape(value) != shape:
                    raise ResultsError(f"{self.part}: dataset /{key} at t = {t:.6g} s has shape "
                                       f"{np.shape(value)}, expected {shape}")
        np.concatenate(items, axis=None, out=row[:self._width])  # one C call gathers the whole sample
        for sig, source, i0 in self._own_cols:
            row[i0] = np.asarray(sig.value(np.asarray(items[source], dtype=float)), dtype=float)
        self._times[n:] = [t]
        self._n = n + 1  # the sample is buffered as a whole or not at all
        # the first sample goes to disk at once: a killed run's temporary file has the initial state
        if (self._n >= self.flush_every or self._written == 0
                or monotonic() - self._flushed_at > FLUSH_SECONDS):
            self.flush()

    def _start(self, values: dict[str, np.ndarray]) -> None:
        """Create the datasets from the first record.

        Signals the record already carries (``signals/<text>``, computed by the
        simulator) are stored as they come; the others are computed here.
        """
        own = tuple(s for s in self.signals if _signal_key(s.text) not in values)
        for sig in own:
            if sig.source not in values:
                raise ResultsError(f"{self.part}: signal {sig.text!r} needs /{sig.source}, which the "
                                   "simulator does not record")
            if values[sig.source].size != sig.weights.size:
                raise ResultsError(f"{self.part}: signal {sig.text!r} expects {sig.weights.size} entries "
                                   f"per sample in /{sig.source}, which has {values[sig.source].size}")
        self._own = own
        shapes = {k: v.shape for k, v in values.items()}
        for key, shape in shapes.items():
            self._create(key, shape)
            leaf = key.rsplit("/", 1)[-1]
            if key.startswith("bodies/") and leaf in BODY_UNITS:
                self._file[key].attrs["unit"] = BODY_UNITS[leaf]
            elif key in self._units:
                self._file[key].attrs["unit"] = self._units[key]
        self._create_signals()
        cols, i0 = [], 0
        for key, shape in shapes.items():
            size = int(np.prod(shape)) if shape else 1
            cols.append((key, i0, i0 + size, shape))
            i0 += size
        order = list(shapes)
        self._own_cols = [(sig, order.index(sig.source), i0 + k) for k, sig in enumerate(own)]
        self._cols = cols
        self._col_shapes = tuple(shape for _, _, _, shape in cols)
        self._width = i0
        self._buf = np.zeros((0, i0 + len(own)))
        self._shapes = shapes

    def _create_signals(self) -> None:
        """The ``/signals`` group: requested order, own datasets, units and labels on all."""
        group = self._file.require_group("signals")
        group.attrs["order"] = [s.text for s in self.signals]
        for sig in self.signals:
            key = _signal_key(sig.text)
            if key not in self._file:
                self._create(key, ())
            self._file[key].attrs.update({"unit": sig.unit, "label": sig.label, "source": sig.source})

    def _create(self, key: str, shape: tuple[int, ...]) -> None:
        if 0 in shape:  # h5py cannot chunk a zero-width dimension: fixed-size, resized by recreation
            self._file.create_dataset(key, shape=(0,) + shape, dtype="f8")
            return
        per_sample = int(np.prod(shape)) if shape else 1
        rows = max(1, min(1024, 65536 // per_sample))
        self._file.create_dataset(key, shape=(0,) + shape, maxshape=(None,) + shape, dtype="f8",
                                  chunks=(rows,) + shape)

    def flush(self) -> None:
        """Write the buffered samples and flush the file to disk.

        SIGINT/SIGTERM are held meanwhile (:func:`held_interrupts`), so every dataset
        has the same number of samples whenever the file is closed.
        """
        if self._closed or not self._n:
            return
        with held_interrupts():
            n = self._n
            new = self._written + n
            buf = self._buf[:n]
            self._write("time", np.asarray(self._times[:n]), new)
            for key, i0, i1, shape in self._cols:
                self._write(key, np.ascontiguousarray(buf[:, i0:i1]).reshape((n,) + shape), new)
            for sig, _, i0 in self._own_cols:
                self._write(_signal_key(sig.text), np.ascontiguousarray(buf[:, i0]), new)
            self._file.flush()
            self._written = new
            self._t_written = self._times[n - 1]
            del self._times[:n]
            self._n = 0
            self._flushed_at = monotonic()

    def _write(self, key: str, data: np.ndarray, new: int) -> None:
        ds = self._file[key]
        if ds.maxshape[0] is None:
            ds.resize(new, axis=0)
            ds[self._written:new] = data
        else:  # zero-width dataset: recreate at the new length
            attrs = dict(ds.attrs)
            del self._file[key]
            self._file.create_dataset(key, shape=(new,) + ds.shape[1:], dtype="f8").attrs.update(attrs)

    def close(self, stats: Any = None, *, status: str | None = None, message: str | None = None) -> Path:
        """Write the rest, the run statistics, and rename :attr:`part` to the final name.

        SIGINT/SIGTERM are held until the file is complete and renamed.

        Parameters
        ----------
        stats
            A run-statistics dataclass (``flexsim.simulate.RunStats``) or mapping with
            the fields of :data:`STATS_FIELDS`; missing numbers are stored as NaN.
        status, message
            Override ``stats.status`` / ``stats.message`` (e.g. after an exception).

        Returns
        -------
        Path
            The final results file.
        """
        if self._closed:
            return self.path
        with held_interrupts():
            return self._close(stats, status, message)

    def _close(self, stats, status, message) -> Path:
        try:
            try:
                self.flush()
                if self._shapes is None:  # no sample at all: still list the requested signals
                    self._create_signals()
                values = _stats_dict(stats)
                if status is not None:
                    values["status"] = status
                if message is not None:
                    values["message"] = message
                values.setdefault("status", "failed")
                values.setdefault("message", "")
                values.setdefault("t_reached", self.t_last if self.samples else float("nan"))
                attrs = self._file["stats"].attrs
                for name in STATS_FIELDS:
                    value = values.get(name)
                    if name in _STR_STATS:
                        attrs[name] = "" if value is None else str(value)
                    elif name in _INT_STATS:
                        attrs[name] = -1 if value is None else int(value)
                    else:
                        attrs[name] = float("nan") if value is None else float(value)
                for name, value in values.items():  # further counters of the simulator, kept as they are
                    if name not in STATS_FIELDS:
                        attrs[name] = ("\n" if name == "notes" else ", ").join(map(str, value)) \
                            if isinstance(value, (tuple, list)) else value
            finally:
                self._closed = True
                self._file.close()
            from fembs_py.sid.io import publish

            try:
                publish(self.part, self.path)
            except OSError as exc:
                raise ResultsError(f"{self.path}: cannot write the results file ({exc.strerror}); "
                                   f"the data are kept in {self.part}") from None
        finally:
            if self._own_lock:
                self.lock.release()
        log.info("results written to %s (%d samples)", self.path, self.samples)
        return self.path

    def __enter__(self) -> "ResultsWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            self.close()
        elif isinstance(exc, KeyboardInterrupt):
            self.close(status="interrupted", message=f"interrupted at t = {self.t_last:.6g} s")
        else:
            self.close(status="failed", message=f"stopped at t = {self.t_last:.6g} s by {exc_type.__name__}: {exc}")


def _normalized(record: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """``record`` with its keys as dataset paths (no leading or trailing ``/``) and float arrays."""
    return {str(k).strip("/"): np.asarray(v, dtype=float) for k, v in record.items()}


def _signal_key(text: str) -> str:
    return f"signals/{text}"


def _joint_units(model) -> dict[str, str]:
    if model is None:
        return {}
    from flexsim.model.spec import JOINT_UNITS

    units = {}
    for name, joint in model.joints.items():
        u = JOINT_UNITS[joint.type]
        units[f"joints/{name}/position"] = ", ".join(u)
        units[f"joints/{name}/velocity"] = ", ".join(f"{x}/s" for x in u)
        units[f"joints/{name}/reaction"] = "N, N, N, N m, N m, N m"
    return units


# ====================================================================== reading
@dataclass(frozen=True, eq=False)
class BodyResults:
    """Time histories of one body (None where the file has no such dataset)."""

    name: str
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None
    velocity: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    q: np.ndarray | None = None
    qd: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class JointResults:
    """Time histories of one joint: coordinates (nt, ndof), rates, reaction (nt, 6)."""

    name: str
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    reaction: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ResultsStats:
    """The ``/stats`` attributes of a results file (``status = "running"`` in a ``.part`` file)."""

    status: str
    message: str = ""
    t_reached: float = float("nan")
    steps: int = -1
    rejected_steps: int = -1
    newton_iterations: int = -1
    jacobian_evaluations: int = -1
    max_position_drift: float = float("nan")
    max_velocity_drift: float = float("nan")
    cpu_time: float = float("nan")
    integrator: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Results:
    """A whole results file, read into memory.

    Attributes
    ----------
    path
        The file.
    time
        Sample times [s], (nt,).
    bodies, joints
        Per-name histories.
    forces
        ``name -> value`` array (nt, k).
    signals
        ``signal string -> (nt,)`` array, in the order requested.
    units
        ``signal string -> unit``.
    stats
        Run statistics.
    attrs
        The root attributes (model_path, model_toml, format_version, created, flexsim_version).
    """

    path: Path
    time: np.ndarray
    bodies: Mapping[str, BodyResults]
    joints: Mapping[str, JointResults]
    forces: Mapping[str, np.ndarray]
    signals: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    labels: Mapping[str, str]
    stats: ResultsStats
    attrs: Mapping[str, str] = field(default_factory=dict)

    @property
    def model_toml(self) -> str:
        """Text of the model file the results came from."""
        return self.attrs.get("model_toml", "")

    def _get(self, kind: str, table: Mapping, name: str):
        if name not in table:
            have = ", ".join(table) or "none"
            raise ResultsError(f"{self.path}: no {kind} {name!r} in the file (have: {have})")
        return table[name]

    def signal(self, name: str) -> np.ndarray:
        """The requested signal ``name`` (as written in ``[outputs].signals``), (nt,)."""
        return self._get("signal", self.signals, name)

    def body(self, name: str) -> BodyResults:
        return self._get("body", self.bodies, name)

    def joint(self, name: str) -> JointResults:
        return self._get("joint", self.joints, name)

    def force(self, name: str) -> np.ndarray:
        return self._get("force element", self.forces, name)


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_results(path: str | os.PathLike) -> Results:
    """Read a results file (also a ``.part`` file of a run still going or killed).

    Raises
    ------
    ResultsError
        The file is missing, not HDF5, of another format version, or a dataset
        has the wrong length; the message names the file and the dataset.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        hint = ""
        if lock_path(path).is_file() or part_files(path):
            hint = " (a run in progress or a killed one writes a temporary file beside it: " + \
                ", ".join(p.name for p in part_files(path) or [part_path(path)]) + ")"
        raise ResultsError(f"{path}: no such results file{hint}")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ResultsError(f"{path}: not a readable HDF5 results file ({exc})") from None
    with f:
        attrs = {k: _text(v) for k, v in f.attrs.items()}
        version = attrs.get("format_version", "")
        if not version:
            raise ResultsError(f"{path}: not a flexsim results file (no attribute format_version on '/'; "
                               "results files are written by 'flexsim run')")
        if version.split(".")[0] != FORMAT_VERSION.split(".")[0]:
            raise ResultsError(f"{path}: format_version {version!r} on '/', expected {FORMAT_VERSION}")
        if "time" not in f or not isinstance(f["time"], h5py.Dataset):
            raise ResultsError(f"{path}: dataset /time is missing")
        time = f["time"][()]
        nt = len(time)

        def load(key: str) -> np.ndarray:
            data = f[key][()]
            if data.ndim == 0 or data.shape[0] != nt:
                raise ResultsError(f"{path}: dataset /{key} has {data.shape[0] if data.ndim else 0} samples, "
                                   f"/time has {nt}")
            return data

        def group(name: str) -> dict[str, dict[str, np.ndarray]]:
            out = {}
            for item, g in f.get(name, {}).items():
                out[item] = {k: load(f"{name}/{item}/{k}") for k in g if isinstance(g[k], h5py.Dataset)}
            return out

        bodies = {n: BodyResults(n, **{k: v for k, v in d.items() if k in BODY_UNITS})
                  for n, d in group("bodies").items()}
        joints = {n: JointResults(n, **{k: v for k, v in d.items() if k in ("position", "velocity", "reaction")})
                  for n, d in group("joints").items()}
        forces = {n: d["value"] for n, d in group("forces").items() if "value" in d}
        sig = f.get("signals", {})
        signals = {k: load(f"signals/{k}") for k in _signal_order(sig)}
        units = {k: _text(sig[k].attrs.get("unit", "")) for k in signals}
        labels = {k: _text(sig[k].attrs.get("label", k)) for k in signals}
        st = {k: v.item() if hasattr(v, "item") else v for k, v in f["stats"].attrs.items()} \
            if "stats" in f else {"status": "unknown"}
        stats = ResultsStats(**{k: (_text(v) if k in _STR_STATS else v) for k, v in st.items()
                                if k in STATS_FIELDS},
                             extra={k: v for k, v in st.items() if k not in STATS_FIELDS})
    return Results(path, time, bodies, joints, forces, signals, units, labels, stats, attrs)


def _signal_order(group) -> list[str]:
    """Signal names in the order requested (the ``order`` attribute), else alphabetical."""
    names = list(group)
    order = [_text(n) for n in getattr(group, "attrs", {}).get("order", [])]
    return [n for n in order if n in names] + [n for n in names if n not in order]

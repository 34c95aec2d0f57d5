"""The incremental results writer: buffered samples, periodic flushes, the rename at the end."""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import logging
import os
from time import monotonic
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from flexsim import __version__
from flexsim.errors import ResultsError
from flexsim.machine import machine_info
from .layout import FORMAT_VERSION, FLUSH_SECONDS, STATS_FIELDS, INT_STATS, STR_STATS, BODY_UNITS
from .output import OutputLock, check_results_output, held_interrupts

log = logging.getLogger(__name__)


def stats_dict(stats: Any) -> dict[str, Any]:
    """The run statistics ``stats`` (a dataclass, a mapping or None) as a plain dict."""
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
        from fembs_py.files import temp_path_beside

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
                root["machine"] = machine_info()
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

    def set_settings(self, settings: Any) -> None:
        """Record the run's effective settings (:class:`flexsim.settings.RunSettings`, the
        model file's with the command line's or the API's changes) as the root attribute
        ``settings``: a JSON object of its fields (SI units: t_end, step, output_step,
        max_cpu_time in s; tolerance and atol as given)."""
        import json

        values = {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}
        self._file.attrs["settings"] = json.dumps(values, default=str, sort_keys=True)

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
                values = stats_dict(stats)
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
                    if name in STR_STATS:
                        attrs[name] = "" if value is None else str(value)
                    elif name in INT_STATS:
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
            from fembs_py.files import publish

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
    from flexsim.joint_types import JOINT_TYPES

    units = {}
    for name, joint in model.joints.items():
        u = JOINT_TYPES[joint.type].units
        units[f"joints/{name}/position"] = ", ".join(u)
        units[f"joints/{name}/velocity"] = ", ".join(f"{x}/s" for x in u)
        units[f"joints/{name}/reaction"] = "N, N, N, N m, N m, N m"
    return units

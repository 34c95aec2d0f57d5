"""The runs of a study as tasks: in this process, on a LocalCluster or on a running Dask cluster.

A study hands :meth:`StudyRuns.run` the (model, settings) pairs it needs and gets the
outcomes back in the same order; where they ran (:class:`batch_tasks.Parallel`) does not
change them. What travels to a worker is the model file's path and the settings when the
model is the file on disk (the worker loads it, SID files included, from the same path:
a cluster needs the files on a file system every worker sees), else the model object
itself, pickled.

The per-run cache: every finished run is stored as ``run-<key>.npz`` in ``cache_dir``
(key: the model's content hash, the settings and the runner), and with ``resume=True`` a
stored run is reused instead of run again, so an interrupted study continues where it
stopped. Counts of ran / failed / reused runs are kept for the summary.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from batch_tasks import Parallel, TaskOutcome, TaskPool
from batch_tasks.errors import TaskError
from flexsim.errors import FlexsimError

from .runs import RunOutcome, RunSettings, expected_steps, model_hash, simulator_runner

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FileRun:
    """A run of the model file ``path`` (loaded on the worker) with ``settings``."""

    path: str
    settings: RunSettings


@dataclass(frozen=True)
class ObjectRun:
    """``runner(model, settings)`` with the objects themselves (pickled to the worker)."""

    runner: Callable
    model: Any
    settings: RunSettings


#: Models loaded in this process (a worker keeps the few its tasks share): path -> (stamp, model).
_MODELS: "OrderedDict[str, tuple[tuple, Any]]" = OrderedDict()
_MODELS_LOCK = threading.Lock()
#: How many loaded model files a process keeps (the scenes of a study map, a sweep's model).
MODEL_CACHE_SIZE = 8


def _stamp(path: Path) -> tuple:
    st = path.stat()
    return (st.st_size, st.st_mtime_ns)


def cached_model(path: str | os.PathLike):
    """``flexsim.load(path)``, loaded once per process while the file and its SID files are unchanged.

    Every task of a study or a sweep on a worker loads the same model file; loading it
    (its SID files above all: 0.6 s CPU for ``examples/engine``) is done by the first of
    them and the others reuse the validated :class:`flexsim.Model` (its records are frozen,
    a run builds its own system from them). A change of the model file (size, modification
    time) or of any SID file it reads (:func:`~flexsim.studies.runs.model_hash`) loads it
    again.

    Raises
    ------
    ModelFileError
        As :func:`flexsim.load`.
    """
    import flexsim

    key = str(Path(path).absolute())
    try:
        stamp = _stamp(Path(key))
    except OSError:
        return flexsim.load(key)  # the loader names the missing file
    with _MODELS_LOCK:
        hit = _MODELS.get(key)
        if hit is not None and hit[0][0] == stamp and model_hash(hit[1].spec) == hit[0][1]:
            _MODELS.move_to_end(key)
            return hit[1]
    model = flexsim.load(key)
    with _MODELS_LOCK:
        _MODELS[key] = ((stamp, model_hash(model.spec)), model)
        while len(_MODELS) > MODEL_CACHE_SIZE:
            _MODELS.popitem(last=False)
    return model


def run_file(task: FileRun) -> RunOutcome:
    """Run the model file on the simulator (the task of a study run; the file loaded once per worker)."""
    return simulator_runner(cached_model(task.path).spec, task.settings)


def run_object(task: ObjectRun) -> RunOutcome:
    """``task.runner(task.model, task.settings)``."""
    return task.runner(task.model, task.settings)


#: The warm-up scene: a flexible beam (one bending mode) on a revolute joint and a rigid pendulum,
#: 20 ms: it calls the rigid-body, joint and flexible-body kernels and the beam-form cache.
WARM_UP_MODEL = """
[simulation]
t_end = 0.02
integrator = "gen-alpha"
step = 0.005
output_step = 0.01
gravity = [0.0, -9.81, 0.0]
second_order = true
[bodies.strip]
type = "beam"
length = 0.5
material = "steel"
section = { type = "rectangle", width = 0.004, height = 0.04 }
boundary = "clamped-free"
modes = { bending_xy = [1] }
[bodies.bob]
type = "rigid"
mass = 1.0
inertia = [1e-3, 1e-3, 1e-3]
position = [0.0, -0.5, 0.0]
frames = { pivot = { position = [0.0, 0.5, 0.0] } }
""" + "".join(f"""[joints.{joint}]
type = "revolute"
body1 = "world"
body2 = "{body}"
frame2 = "{frame}"
axis = [0.0, 0.0, 1.0]
""" for joint, body, frame in (("shaft", "strip", "a"), ("pin", "bob", "pivot")))


#: Compiles of flexsim kernels in this process: during the warm-up and after it (numba reports a
#: compile only when its disk cache has no entry; loading from the cache is not counted).
_COMPILES = {"warm_up": 0, "after": 0, "phase": "before", "listener": None}


def _count_compiles() -> None:
    """Count numba's compile events of flexsim kernels in this process (idempotent)."""
    if _COMPILES["listener"] is not None:
        return
    from numba.core import event

    class _Counter(event.Listener):
        def on_start(self, ev) -> None:
            disp = (ev.data or {}).get("dispatcher")
            if (getattr(getattr(disp, "py_func", None), "__module__", "") or "").startswith("flexsim."):
                key = "warm_up" if _COMPILES["phase"] == "warm_up" else "after"
                _COMPILES[key] += 1

        def on_end(self, ev) -> None:
            pass

    _COMPILES["listener"] = _Counter()
    event.register("numba:compile", _COMPILES["listener"])


def kernel_compiles() -> dict[str, int]:
    """``{"warm_up": n, "after": m}``: kernels this process compiled in its warm-up and since
    (``after`` stays 0 when the warm-up covered what the tasks run: no task compiles)."""
    return {"warm_up": _COMPILES["warm_up"], "after": _COMPILES["after"]}


def warm_up_kernels() -> None:
    """Load the simulator's compiled kernels once on a worker (from numba's disk cache).

    Runs :data:`WARM_UP_MODEL` in memory, so that no task pays the load (or, on a cold
    cache, the compile: then the first worker compiles and writes the cache, which every
    later worker on a machine that shares ``NUMBA_CACHE_DIR`` loads). Compiles are counted
    from here on (:func:`kernel_compiles`).
    """
    import tempfile

    from flexsim.api import loads

    _count_compiles()
    _COMPILES["phase"] = "warm_up"
    try:
        # into a results file, so that the writer's modules (h5py) are loaded here too, not by a sweep's first point
        with tempfile.TemporaryDirectory(prefix="flexsim-warm-up-") as tmp:
            loads(WARM_UP_MODEL).run(os.path.join(tmp, "warm-up.results.h5"), plot=False)
    finally:
        _COMPILES["phase"] = "after"


def _runner_name(runner: Callable) -> str:
    """``module.name`` of a runner function, or of its class for a callable object."""
    name = getattr(runner, "__qualname__", None) or type(runner).__qualname__
    return f"{getattr(runner, '__module__', None) or type(runner).__module__}.{name}"


def _file_path(model) -> str | None:
    """The model's file when the model is that file's content (then a worker can load it)."""
    path, text = getattr(model, "path", None), getattr(model, "text", None)
    if path is None or text is None:
        return None
    try:
        return str(Path(path).absolute()) if Path(path).read_text(encoding="utf-8") == text else None
    except (OSError, UnicodeDecodeError):
        return None


def failed_outcome(reason: str, cpu_time: float = 0.0) -> RunOutcome:
    """A run that could not be carried out (no samples)."""
    return RunOutcome("failed", reason, 0.0, cpu_time if np.isfinite(cpu_time) else 0.0, np.zeros(0), {}, {})


class StudyRuns:
    """Where a study's runs go, the per-run cache and the counts.

    Parameters
    ----------
    workers
        1: in this process, one after the other (as without Dask); N: a ``LocalCluster``
        of N single-threaded worker processes; None: one per core.
    scheduler
        Address of a running Dask scheduler (``tcp://host:8786``); overrides ``workers``.
    retries
        Extra tries of a task whose worker raised a transient error (a killed worker's
        task is rescheduled by Dask anyway).
    cache_dir
        Directory of the per-run cache (None: runs are not stored).
    resume
        Reuse the runs stored in ``cache_dir`` instead of running them again.
    progress
        Progress bar (None: when stderr is a terminal).

    Use as a context manager to keep one cluster for all the batches of a study.
    """

    def __init__(self, workers: int | None = 1, scheduler: str | None = None, *, retries: int = 2,
                 cache_dir: str | os.PathLike | None = None, resume: bool = False, progress: bool | None = None):
        try:
            self.parallel = Parallel(workers=workers, scheduler=scheduler, retries=retries, progress=progress)
        except TaskError as exc:
            raise FlexsimError(str(exc)) from None
        if resume and cache_dir is None:
            raise FlexsimError("resume needs a cache directory (cache_dir) holding the runs of the interrupted study")
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.resume = bool(resume)
        self.pool = TaskPool(self.parallel, error=FlexsimError, warm_up=warm_up_kernels)
        self.ran = self.failed = self.reused = 0
        self.machines: set[str] = set()
        #: every task's own outcome (CPU and wall time on its worker, start), in arrival order
        self.tasks: list[TaskOutcome] = []
        self._count = threading.Lock()  # arrivals of batches that run together (:meth:`together`)

    def __enter__(self) -> "StudyRuns":
        self.pool.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.pool.__exit__(*exc)

    @property
    def slots(self) -> int:
        """Runs that can go at once (for studies that submit ahead, like the mode ladder)."""
        return 1 if self.parallel.in_process else self.parallel.n_workers if self.parallel.scheduler is None \
            else self.pool.n_slots()

    def machine(self) -> str:
        """The machine line of a study's figures: this one, and the workers' when they ran elsewhere."""
        from .output import machine_info

        here = machine_info()
        if self.parallel.in_process or not self.machines:
            return here
        return f"{here}; runs on {len(self.machines)} machine(s): {', '.join(sorted(self.machines))}"

    def summary(self) -> str:
        """``"12 ran (1 failed), 3 reused"``."""
        return f"{self.ran} ran ({self.failed} failed), {self.reused} reused"

    def together(self, studies: Sequence[Callable[["StudyRuns"], Any]]) -> list:
        """Run several studies at once so that all their runs are tasks of the cluster together.

        Each study runs its batches one after the other, and a batch ends with workers
        idle behind its longest run; the map over several scenes is several studies, so
        running them one after the other leaves the cluster idle at the end of each. Here
        every ``study(self)`` runs in a thread of this process (they wait for the cluster,
        and one study's own work between its batches, loading variants or judging runs,
        overlaps the others' runs), the cluster starts before any of them, and their
        batches go to the scheduler as they come. In process (``workers=1``) the studies
        run one after the other. Results are those of running each study alone. An
        interrupt (Ctrl-C) while they run stops every study's batch at once (its unfinished
        tasks cancelled) and is raised; finished runs are in the cache for ``resume``.

        Parameters
        ----------
        studies
            Callables of this :class:`StudyRuns` that run one study each, e.g.
            ``lambda runs: stability_study(spec, ..., runs=runs)``.

        Returns
        -------
        list
            Each study's return value, in the order of ``studies``. The first study that
            raised re-raises its error after the others ended.
        """
        studies = list(studies)
        with self:
            if self.parallel.in_process or len(studies) < 2:
                return [study(self) for study in studies]
            self.pool.client  # noqa: B018 (one cluster, started before the threads)
            from concurrent.futures import ThreadPoolExecutor, wait

            threads = ThreadPoolExecutor(max_workers=len(studies), thread_name_prefix="study")
            try:
                futures = [threads.submit(study, self) for study in studies]
                wait(futures)
            except BaseException:
                # Ctrl-C (or any error) here: the studies' batches end now, not after their runs;
                # the runs already stored in the cache stay for --resume
                self.pool.stop()
                raise
            finally:
                threads.shutdown(wait=True, cancel_futures=True)
                self.pool.reopen()
            return [f.result() for f in futures]

    # -- cache -------------------------------------------------------------------------
    def count(self, task: TaskOutcome, ok: bool) -> None:
        """Count one task that ran (``ok``: its run succeeded) and keep its outcome and machine."""
        with self._count:
            self.ran += 1
            self.failed += not ok
            self.machines.add(task.machine)
            self.tasks.append(replace(task, value=None))

    def _cache_path(self, runner, model, settings: RunSettings) -> Path | None:
        if self.cache_dir is None:
            return None
        key = json.dumps({"model": model_hash(model), "settings": settings.key(), "runner": _runner_name(runner)},
                         sort_keys=True, default=str)
        return self.cache_dir / f"run-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"

    def _load(self, path: Path | None) -> RunOutcome | None:
        if path is None or not self.resume or not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                return RunOutcome.from_npz(data)
        except (OSError, ValueError, KeyError) as exc:
            log.warning("ignoring unreadable run cache %s (%s)", path, exc)
            return None

    @staticmethod
    def _store(path: Path | None, out: RunOutcome) -> None:
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + f".{os.getpid()}.tmp.npz")
        np.savez(tmp, **out.to_npz_dict())
        os.replace(tmp, path)

    # -- running -----------------------------------------------------------------------
    def run(self, runner: Callable, model, settings: Sequence[RunSettings], label: str = "runs") -> list[RunOutcome]:
        """``runner(model, s)`` for each ``s``, in order (see :meth:`run_pairs`)."""
        return self.run_pairs(runner, [(model, s) for s in settings], label)

    def run_pairs(self, runner: Callable, pairs: Sequence[tuple[Any, RunSettings]],
                  label: str = "runs") -> list[RunOutcome]:
        """``runner(model, settings)`` for each pair, as tasks; outcomes in the order of ``pairs``.

        A run the cache holds (``resume``) is reused; every new run is stored as it
        arrives, so an interrupt loses only the runs under way. On a cluster the runs of
        most expected steps start first (:func:`~flexsim.studies.runs.expected_steps`). A task Dask could not
        finish (its workers kept dying) is a failed run with Dask's reason.
        """
        outcomes: list[RunOutcome | None] = [None] * len(pairs)
        paths = [self._cache_path(runner, m, s) for m, s in pairs]
        todo = []
        for i, (path, (model, settings)) in enumerate(zip(paths, pairs)):
            hit = self._load(path)
            if hit is not None:
                outcomes[i] = hit
                self.reused += 1
            else:
                todo.append(i)
        tasks = []
        for i in todo:
            model, settings = pairs[i]
            file = _file_path(model) if runner is simulator_runner else None
            tasks.append(FileRun(file, settings) if file is not None else ObjectRun(runner, model, settings))

        def arrived(o: TaskOutcome) -> None:
            i = todo[o.index]
            out = o.value if o.ok else failed_outcome(f"the task failed: {o.error}", o.cpu_time)
            if o.machine:
                out = replace(out, machine=o.machine)
            outcomes[i] = out
            self.count(o, out.ok)
            if o.ok:
                self._store(paths[i], out)

        if tasks:
            # on a cluster the long runs first (the tightest tolerances, the smallest steps), so that
            # a batch does not end with one worker on its longest run
            costs = None if self.parallel.in_process else [expected_steps(*pairs[i]) for i in todo]
            self.pool.map(_run_task, tasks, label=label, on_result=arrived, costs=costs)
        return outcomes  # type: ignore[return-value]


def _run_task(task: FileRun | ObjectRun) -> RunOutcome:
    return run_file(task) if isinstance(task, FileRun) else run_object(task)


def study_runs(runs: StudyRuns | None) -> StudyRuns:
    """``runs``, or runs in this process without a cache (what a study does by default)."""
    return runs if runs is not None else StudyRuns()

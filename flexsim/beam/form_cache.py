"""A file cache of bending eigenforms, so that loading a model skips ``scipy.optimize``.

:func:`flexsim.beam.eigenforms.bending_form` polishes ``beta L`` with Brent's root finder
and the normalization with a bounded scalar minimization; importing ``scipy.optimize``
for them is most of ``flexsim.load`` (~0.5 CPU-s). Their results depend only on the end
conditions, the ordinal, the length, the code of ``eigenforms.py`` and the numpy and
scipy releases, so they are kept in a JSON file named by a hash of the last three: a
change of any of them starts a new file. Numbers are stored as ``float.hex`` strings,
so a form read back has the bits it was computed with.

The folder is ``$FLEXSIM_CACHE_DIR``, else ``$NUMBA_CACHE_DIR/flexsim`` (beside the
compiled kernels, e.g. in CI), else ``$XDG_CACHE_HOME/flexsim`` or ``~/.cache/flexsim``.
The file is replaced whole (temporary name, rename); an unreadable, damaged or
unwritable cache is ignored (logged at DEBUG) and the forms are computed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

log = logging.getLogger(__name__)

_FORMAT = 1


def cache_dir() -> Path:
    """The cache folder (see the module doc); it may not exist yet."""
    env = os.environ
    if env.get("FLEXSIM_CACHE_DIR"):
        return Path(env["FLEXSIM_CACHE_DIR"])
    if env.get("NUMBA_CACHE_DIR"):
        return Path(env["NUMBA_CACHE_DIR"]) / "flexsim"
    base = env.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "flexsim"


def _versions_hash() -> str:
    from importlib.metadata import PackageNotFoundError, version

    import numpy as np

    source = Path(__file__).with_name("eigenforms.py").read_bytes()
    try:
        scipy_version = version("scipy")
    except PackageNotFoundError:
        scipy_version = "?"
    text = f"{_FORMAT}|{np.__version__}|{scipy_version}|".encode() + source
    return hashlib.sha256(text).hexdigest()[:16]


class FormCache:
    """``key -> (beta_l, coef)`` read once from the cache file, written back on :meth:`put`."""

    def __init__(self, path: Path | None = None):
        self.path = path if path is not None else cache_dir() / f"bending-forms-{_versions_hash()}.json"
        self._entries: dict[str, list[str]] | None = None

    def _load(self) -> dict[str, list[str]]:
        if self._entries is None:
            self._entries = {}
            try:
                data = json.loads(self.path.read_text())
                if isinstance(data, dict):
                    self._entries = {k: v for k, v in data.items()
                                     if isinstance(v, list) and len(v) == 5 and all(isinstance(s, str) for s in v)}
            except FileNotFoundError:
                pass
            except (OSError, ValueError) as exc:
                log.debug("bending-form cache %s not read: %s", self.path, exc)
        return self._entries

    def get(self, key: str) -> tuple[float, list[float]] | None:
        """``(beta_l, [c1..c4])`` stored under ``key``, or None."""
        entry = self._load().get(key)
        if entry is None:
            return None
        try:
            values = [float.fromhex(s) for s in entry]
        except ValueError:
            return None
        return values[0], values[1:]

    def put(self, key: str, beta_l: float, coef) -> None:
        """Store a form and rewrite the file (atomically; failures only logged)."""
        entries = self._load()
        entries[key] = [float(beta_l).hex()] + [float(c).hex() for c in coef]
        tmp = self.path.with_name(f"{self.path.name}.{os.getpid()}.tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps(entries, sort_keys=True))
            os.replace(tmp, self.path)
        except OSError as exc:
            log.debug("bending-form cache %s not written: %s", self.path, exc)
            try:
                tmp.unlink()
            except OSError:
                pass


_CACHE: FormCache | None = None


def form_cache() -> FormCache:
    """The process's cache (folder fixed at the first call)."""
    global _CACHE
    if _CACHE is None:
        _CACHE = FormCache()
    return _CACHE

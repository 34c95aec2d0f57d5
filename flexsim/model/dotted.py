"""Model data in Python: plain values from numpy and paths, and changes by dotted key.

A dotted key is the model file's key path: ``"bodies.rod.damping"`` is ``damping`` in
``[bodies.rod]``, ``"simulation.options.rho_inf"`` is ``rho_inf`` in
``[simulation.options]``. These helpers only place values; what a value may be is decided
by the one validation of the format (:func:`flexsim.model.loader.load_data`).
"""

from __future__ import annotations

import copy
import os
from typing import Any, Mapping

from flexsim.errors import ModelFileError

from .fields import did_you_mean

#: Top-level tables whose entries are named elements (the name must exist to be changed).
NAMED_TABLES = {"bodies": "body", "joints": "joint", "forces": "force element"}


def plain(value: Any, key: str = "") -> Any:
    """``value`` as the kinds :mod:`tomllib` returns (dict, list, str, int, float, bool).

    numpy scalars and arrays become numbers and (nested) lists, tuples lists, paths
    strings; a mapping's keys must be strings.

    Raises
    ------
    ModelFileError
        A value of another kind, naming its dotted ``key``.
    """
    if type(value) in (bool, int, float, str):  # not numpy's float64, a float subclass
        return value
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ModelFileError(f"table keys are strings, got {k!r}", key=key or None)
            out[k] = plain(v, f"{key}.{k}" if key else k)
        return out
    if isinstance(value, (list, tuple)):
        return [plain(v, f"{key}.{i}") for i, v in enumerate(value)]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    tolist = getattr(value, "tolist", None)  # numpy arrays and scalars
    if callable(tolist) and type(value).__module__.startswith("numpy"):
        return plain(tolist(), key)
    raise ModelFileError(f"cannot use a {type(value).__name__} ({value!r}) in a model: expected a "
                         "table, array, string, number or boolean", key=key or None)


def set_values(data: dict, changes: Mapping[str, Any], where=None) -> dict:
    """Copy of model ``data`` with ``changes`` (dotted key -> value; None deletes the key).

    The tables on the way to the key must exist for a named element
    (``bodies.NAME``, ``joints.NAME``, ``forces.NAME``); deeper missing tables
    (``joints.crank.initial``, ``simulation.options``) are created.

    Parameters
    ----------
    where
        The model's name in error messages.

    Raises
    ------
    ModelFileError
        Naming the key: empty parts, no such element, a value where a table is needed,
        or a value of a kind no model file holds.
    """
    out = copy.deepcopy(data)
    for key, value in changes.items():
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise ModelFileError(f"expected a dotted key such as 'bodies.rod.damping', got {key!r}", where)
        parts = key.split(".")
        table = out
        for depth, part in enumerate(parts[:-1]):
            if part not in table:
                if depth == 1 and parts[0] in NAMED_TABLES:
                    have = list(table)
                    raise ModelFileError(f"no {NAMED_TABLES[parts[0]]} {part!r}{did_you_mean(part, have)} "
                                         f"({parts[0]}: {', '.join(have) or 'none'})", where,
                                         ".".join(parts[:2]))
                table[part] = {}
            table = table[part]
            if not isinstance(table, dict):
                raise ModelFileError(f"{'.'.join(parts[:depth + 1])} is a value, not a table, so it has "
                                     f"no key {parts[depth + 1]!r}", where, key)
        if value is None:
            table.pop(parts[-1], None)
        else:
            table[parts[-1]] = plain(value, key)
    return out

"""Write model data (the dict :mod:`tomllib` reads from a model file) back as TOML text.

Exact for the value kinds of the model format: ``tomllib.loads(dumps_toml(d)) == d`` for
nested dicts of ``str`` keys holding tables, arrays, strings, floats (``repr``, which
round-trips every IEEE double, and ``inf``/``-inf``/``nan``), integers and booleans.
Tables down to the second level (``[simulation]``, ``[bodies.rod]``, ``[world.frames]``)
become ``[section]`` headers, deeper ones and tables inside arrays inline tables
(``rotation = { axis = [0, 0, 1], angle = 0.3 }``), as the shipped model files write them;
long arrays are wrapped over several lines. Datetimes (no key of the format takes one)
and every other Python type are refused with a :class:`~flexsim.errors.ModelFileError`
naming the key.

A writer of our own rather than a dependency: the reader is in the standard library
(:mod:`tomllib`), the value kinds are few, and exactness for floats is one ``repr``.
"""

from __future__ import annotations

import math
import re
from typing import Any, Mapping

from flexsim.errors import ModelFileError

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
#: Tables at this depth or shallower are written as ``[a.b]`` sections.
SECTION_DEPTH = 2
#: Arrays of more scalars than this are wrapped, this many per line.
WRAP = 8
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def toml_key(key: str) -> str:
    """A bare key if it is one, else a quoted basic string."""
    return key if _BARE_KEY.match(key) else toml_string(key)


def toml_string(text: str) -> str:
    """A TOML basic string: backslash, quote and control characters escaped."""
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _float(v: float) -> str:
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    text = repr(float(v))  # shortest text that reads back as the same double, e.g. 0.1, 1e-08, 2.0
    return text if any(c in text for c in ".en") else text + ".0"


def _dotted(path: tuple[str, ...]) -> str:
    return ".".join(path)


def toml_value(v: Any, path: tuple[str, ...] = ()) -> str:
    """The TOML text of one value (tables inline).

    Raises
    ------
    ModelFileError
        A value of a kind TOML model files do not hold, naming its dotted key ``path``.
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        if not -(2 ** 63) <= v < 2 ** 63:
            raise ModelFileError(f"the integer {v} does not fit in TOML's 64 bits", key=_dotted(path))
        return str(int(v))
    if isinstance(v, float):
        return _float(v)
    if isinstance(v, str):
        return toml_string(str(v))
    if isinstance(v, Mapping):
        items = [f"{toml_key(_checked_key(k, path))} = {toml_value(x, path + (k,))}" for k, x in v.items()]
        return "{ " + ", ".join(items) + " }" if items else "{}"
    if isinstance(v, list):
        items = [toml_value(x, path + (str(i),)) for i, x in enumerate(v)]
        if len(items) <= WRAP or any(isinstance(x, (list, Mapping)) for x in v):
            return "[" + ", ".join(items) + "]"
        rows = [", ".join(items[i:i + WRAP]) for i in range(0, len(items), WRAP)]
        return "[\n    " + ",\n    ".join(rows) + ",\n]"
    raise ModelFileError(f"cannot write {type(v).__name__} value {v!r} to a model file (expected a "
                         "table, array, string, number or boolean)", key=_dotted(path))


def _checked_key(k: Any, path: tuple[str, ...]) -> str:
    if not isinstance(k, str):
        raise ModelFileError(f"table keys are strings, got {k!r}", key=_dotted(path))
    return k


def dumps_toml(data: Mapping[str, Any]) -> str:
    """TOML text of model data; ``tomllib.loads(dumps_toml(d)) == d``.

    Parameters
    ----------
    data
        Nested dicts with ``str`` keys of tables, lists, ``str``, ``int``, ``float``
        and ``bool`` values (what :func:`tomllib.loads` returns for a model file).

    Raises
    ------
    ModelFileError
        A key that is not a string, or a value of another kind, naming its dotted key.
    """
    lines: list[str] = []

    def section(path: tuple[str, ...], table: Mapping[str, Any]) -> None:
        inline = [(k, v) for k, v in table.items()
                  if not isinstance(v, Mapping) or len(path) + 1 > SECTION_DEPTH]
        subs = [(k, v) for k, v in table.items() if isinstance(v, Mapping) and len(path) + 1 <= SECTION_DEPTH]
        if path and (inline or not subs):
            if lines:
                lines.append("")
            lines.append("[" + ".".join(toml_key(p) for p in path) + "]")
        lines.extend(f"{toml_key(_checked_key(k, path))} = {toml_value(v, path + (k,))}" for k, v in inline)
        for k, v in subs:
            section(path + (_checked_key(k, path),), v)

    if not isinstance(data, Mapping):
        raise ModelFileError(f"a model is a table of tables, got {type(data).__name__}")
    section((), data)
    return "\n".join(lines) + "\n"

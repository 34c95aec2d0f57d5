"""Model variants for the studies: a model file with some keys changed.

The studies change a model's signals, a flexible body's mode list or its
``second_order`` flag. The loader validates files, so a variant is the
model file's TOML data with the change applied, written to a scratch directory
(paths made absolute, so SID and mesh files still resolve) and loaded with
:func:`flexsim.model.load_model` -- the variant is checked exactly like a model
a user writes.
"""

from __future__ import annotations

import copy
import hashlib
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any, Mapping

from flexsim.errors import ModelFileError
from flexsim.model.toml_write import dumps_toml  # noqa: F401 (the one TOML writer; re-exported)

#: Keys holding file names, per body type (relative to the model file).
_FILE_KEYS = ("sid", "mesh")


def read_model_data(path: str | os.PathLike) -> dict:
    """The TOML data of a model file (ModelFileError naming the file if unreadable)."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ModelFileError(f"cannot read the model file ({exc})", path) from None


def absolute_paths(data: dict, base: Path) -> dict:
    """Copy of ``data`` with the bodies' file keys made absolute (relative to ``base``)."""
    out = copy.deepcopy(data)
    for body in (out.get("bodies") or {}).values():
        if not isinstance(body, dict):
            continue
        for key in _FILE_KEYS:
            if isinstance(body.get(key), str) and not Path(body[key]).is_absolute():
                body[key] = str((base / body[key]).resolve())
        shape = body.get("shape")
        if isinstance(shape, dict) and isinstance(shape.get("mesh"), str) and not Path(shape["mesh"]).is_absolute():
            shape["mesh"] = str((base / shape["mesh"]).resolve())
    return out


def body_table(data: dict, body: str, path: Path | None = None) -> dict:
    """``data["bodies"][body]`` (ModelFileError naming the body if it is missing)."""
    try:
        return data["bodies"][body]
    except (KeyError, TypeError):
        raise ModelFileError(f"no body {body!r}; bodies: {', '.join((data.get('bodies') or {}))}",
                             path) from None


def variant_data(data: dict, *, signals=None, bodies: Mapping[str, Mapping[str, Any]] | None = None,
                 simulation: Mapping[str, Any] | None = None) -> dict:
    """Copy of model ``data`` with changes.

    Parameters
    ----------
    signals
        Replace ``[outputs].signals`` (and switch plotting off).
    bodies
        Per body name, keys to set (a value None deletes the key), e.g.
        ``{"rod": {"modes": [1, 2], "second_order": False}}``.
    simulation
        Keys of ``[simulation]`` to set.
    """
    out = copy.deepcopy(data)
    if signals is not None:
        out.setdefault("outputs", {})
        out["outputs"]["signals"] = list(signals)
        out["outputs"]["plot"] = False
    for name, changes in (bodies or {}).items():
        table = body_table(out, name)
        for k, v in changes.items():
            if v is None:
                table.pop(k, None)
            else:
                table[k] = copy.deepcopy(v)
    if simulation:
        out.setdefault("simulation", {}).update(copy.deepcopy(dict(simulation)))
    return out


def load_variant(model_path: str | os.PathLike, data: dict, directory: str | os.PathLike | None = None):
    """Load ``data`` (a changed copy of the model file's TOML) as a ModelSpec.

    The text goes to ``<directory>/<stem>-<hash>.toml`` (a fresh temporary
    directory if None) with absolute file paths; errors name that file and
    the original.
    """
    from flexsim.model import load_model

    model_path = Path(model_path).absolute()
    text = dumps_toml(absolute_paths(data, model_path.parent))
    digest = hashlib.sha256(text.encode()).hexdigest()[:10]
    directory = Path(directory) if directory is not None else Path(tempfile.mkdtemp(prefix="flexsim-study-"))
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / f"{model_path.stem}-{digest}.toml"
    if not target.exists():
        tmp = target.with_name(target.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    try:
        return load_model(target)
    except ModelFileError as exc:
        raise ModelFileError(f"variant of {model_path} is invalid: {exc}", target) from None

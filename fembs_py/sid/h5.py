"""The native HDF5 form of the SID (``.sid.h5``): reader and writer.

Layout, format_version 1 (documented in ``docs/sid-format.md``)::

    /                      attrs format = "SID", format_version = 1, name, comment
    /refmod                attrs mass [kg]; dataset ielastq (nq,) strings
    /frame/<i>             one group per node, i = 0, 1, ... (file order);
                           attrs name, rframe; Taylor groups origin, phi, psi, AP [, sigma]
    /body/<term>           Taylor groups mdCM J Ct Cr Me Gr Ge Oe ksigma Ke De
    <Taylor group>         attrs order, nrow, ncol, nq, nqn, structure;
                           datasets m0 (nrow, ncol) float64, m1 (nrow, ncol, nq) if order 1
    /surface               optional: points (n, 3) [m], triangles (m, 3) int64, modes (nq, n, 3) [m]
    /load_cases/<i>        optional: attrs name, kind, node, component; dataset matrix (nq, nq)
    /provenance            optional: string attributes
    /validation            optional: one dataset per named array

All arrays are stored as float64 exactly as held in memory, so a write/read
cycle is bit-exact.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import SIDFormatError, SIDValueError
from ..files import atomic_output
from .model import BODY_TERMS, NODE_TERMS, SID, LoadCase, Node, SurfaceMesh, Taylor

FORMAT_NAME = "SID"
FORMAT_VERSION = 1
SUPPORTED_VERSIONS = (1,)
_TAYLOR_ATTRS = ("order", "nrow", "ncol", "nq", "nqn", "structure")


# --------------------------------------------------------------------------- writer
#: HDF5 file-format bounds of the writer. From the 1.8 format on, every metadata
#: structure (superblock, object headers with the attributes, B-trees, heaps) carries a
#: checksum that the library verifies on reading, so a damaged header is reported
#: instead of being followed (the 1.6 "earliest" format has none, and a flipped byte
#: there can crash the HDF5 library). The 1.10 format also indexes a one-chunk dataset
#: without a B-tree, which keeps small files small. Readable by HDF5 1.10 and later.
LIBVER = ("v110", "v110")


def _set_str(obj, key: str, value: str) -> None:
    """A string attribute, fixed-length UTF-8 (kept in the checksummed object header)."""
    import h5py

    data = value.encode("utf-8")
    obj.attrs.create(key, np.array(data, dtype=h5py.string_dtype("utf-8", max(len(data), 1))))


def _strings(values) -> np.ndarray:
    """Fixed-length UTF-8 strings: stored in the dataset itself, not in a global heap."""
    import h5py

    data = [str(v).encode("utf-8") for v in values]
    width = max([len(d) for d in data] + [1])
    return np.array(data, dtype=h5py.string_dtype("utf-8", width)).reshape(np.shape(values))


def _create(group, name: str, data: np.ndarray, **options) -> None:
    """A dataset with a Fletcher-32 checksum of its data (chunked) whenever it has any."""
    data = np.asarray(data)
    if data.ndim and data.size:
        options["fletcher32"] = True
    group.create_dataset(name, data=data, **options)


def _write_taylor(group, name: str, t: Taylor) -> None:
    g = group.create_group(name)
    for key, value in zip(_TAYLOR_ATTRS, (t.order, t.nrow, t.ncol, t.nq, t.nqn, t.structure)):
        g.attrs[key] = np.int64(value)
    _create(g, "m0", t.m0)
    if t.m1 is not None:
        _create(g, "m1", t.m1)


def _index_width(n: int) -> int:
    return max(4, len(str(max(n - 1, 0))))


def _numbered_groups(parent, items):
    """``(group, item)`` for each item, in a new subgroup of ``parent`` named by its index
    (zero-padded, so that the names sort in order)."""
    width = _index_width(len(items))
    for i, item in enumerate(items):
        yield parent.create_group(f"{i:0{width}d}"), item


def write(path: str | os.PathLike, sid: SID, *, gr_layout: str = "axis",
          ge_layout: str | None = None) -> None:
    """Write ``sid`` to an HDF5 file, atomically (temporary name + rename).

    ``gr_layout`` and ``ge_layout`` are accepted for a uniform writer interface and
    ignored: the HDF5 form is always axis-grouped.
    """
    import h5py

    for key in sid.validation:
        if "/" in key or not key:
            raise SIDValueError(f"validation array name {key!r}: must be non-empty without '/'")
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w", libver=LIBVER) as f:
            _write_file(f, sid)


def _write_file(f, sid: SID) -> None:
    _set_str(f, "format", FORMAT_NAME)
    f.attrs["format_version"] = np.int64(FORMAT_VERSION)
    _set_str(f, "name", sid.name)
    _set_str(f, "comment", sid.comment)
    refmod = f.create_group("refmod")
    refmod.attrs["mass"] = np.float64(sid.mass)
    _create(refmod, "ielastq", _strings(sid.ielastq))
    for g, node in _numbered_groups(f.create_group("frame"), sid.nodes):
        _set_str(g, "name", node.name)
        _set_str(g, "rframe", node.rframe)
        for term in NODE_TERMS:
            t = getattr(node, term)
            if t is not None:
                _write_taylor(g, term, t)
    body = f.create_group("body")
    for term in BODY_TERMS:
        _write_taylor(body, term, getattr(sid, term))
    if sid.surface is not None:
        s = f.create_group("surface")
        _create(s, "points", sid.surface.points)
        _create(s, "triangles", sid.surface.triangles)
        _create(s, "modes", sid.surface.modes, compression="gzip", compression_opts=4, shuffle=True)
    if sid.load_cases:
        for g, case in _numbered_groups(f.create_group("load_cases"), sid.load_cases):
            _set_str(g, "name", case.name)
            _set_str(g, "kind", case.kind)
            _set_str(g, "node", case.node)
            g.attrs["component"] = np.int64(case.component)
            _create(g, "matrix", np.asarray(case.matrix, dtype=float))
    if sid.provenance:
        prov = f.create_group("provenance")
        for key, value in sid.provenance.items():
            _set_str(prov, str(key), str(value))
    if sid.validation:
        val = f.create_group("validation")
        for key, value in sid.validation.items():
            arr = np.asarray(value)
            try:
                if arr.dtype.kind in "US":  # labels, e.g. load-case names
                    _create(val, key, _strings(arr.astype(str)))
                else:
                    _create(val, key, arr)
            except TypeError as exc:
                raise SIDValueError(f"validation array {key!r} cannot be stored ({exc})") from None


# --------------------------------------------------------------------------- reader
#: What h5py and the HDF5 library raise on a damaged file: a corrupt object header
#: or B-tree gives RuntimeError, OSError, KeyError or ValueError; a garbled dataspace
#: TypeError, IndexError, OverflowError or MemoryError; a garbled string UnicodeError.
#: The reader turns each into a SIDFormatError naming the file and the object.
H5_ERRORS = (RuntimeError, OSError, KeyError, ValueError, TypeError, IndexError, OverflowError,
             MemoryError, UnicodeError)

#: Largest dataset the reader loads whose shape it cannot check in advance (surface,
#: validation), as a multiple of the file size: data are stored uncompressed except
#: the surface modes (gzip, compression ratio well below 64 for float64 data), so a
#: larger dataset is a corrupt shape, not data.
MAX_EXPANSION = 64
#: ... but a few MiB are always allowed (small files with chunked fill values).
MIN_DATASET_BYTES = 1 << 24


class _Reader:
    def __init__(self, f, path: str, file_size: int):
        self.f = f
        self.path = path
        self.max_bytes = max(MAX_EXPANSION * file_size, MIN_DATASET_BYTES)
        self.where = "the file"  # the object being read, for the message of an h5py failure

    def error(self, message: str) -> SIDFormatError:
        return SIDFormatError(message, self.path)

    def corrupt(self, exc: BaseException) -> SIDFormatError:
        reason = str(exc).strip() or type(exc).__name__
        return self.error(f"{self.where} cannot be read: the file is damaged or was not written by "
                          f"a SID writer ({type(exc).__name__}: {reason})")

    def get(self, name: str, kind):
        """The object at ``name`` if it is a ``kind`` (h5py.Group/Dataset), None if absent.

        A link that exists but whose object cannot be opened (a damaged header) is an
        error, not an absent object.
        """
        import h5py

        self.where = f"{'group' if kind is h5py.Group else 'dataset'} '{name}'"
        try:
            obj = self.f[name]
        except KeyError as exc:
            try:
                link = self.f.get(name, getlink=True)
            except H5_ERRORS:
                link = None
            if link is None:
                return None
            raise self.corrupt(exc) from None
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None
        return obj if isinstance(obj, kind) else None

    def has(self, obj, name: str) -> bool:
        self.where = f"'{obj.name.rstrip('/')}/{name}'"
        try:
            return obj.get(name, getlink=True) is not None
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None

    def keys(self, obj) -> list[str]:
        self.where = f"group '{obj.name}'"
        try:
            return list(obj.keys())
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None

    def attr_names(self, obj) -> list[str]:
        self.where = f"the attributes of '{obj.name}'"
        try:
            return list(obj.attrs.keys())
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None

    def group(self, name: str):
        import h5py

        obj = self.get(name, h5py.Group)
        if obj is None:
            raise self.error(f"missing group '{name}'")
        return obj

    def dataset(self, name: str, dtype=float, shape: tuple[int, ...] | None = None) -> np.ndarray:
        """The data of dataset ``name``; its ``shape`` is checked before reading when given."""
        import h5py

        obj = self.get(name, h5py.Dataset)
        if obj is None:
            raise self.error(f"missing dataset '{name}'")
        try:
            have = tuple(obj.shape) if obj.shape is not None else ()
            if shape is not None and have != shape:
                raise self.error(f"dataset '{name}': shape {have} does not match {shape}")
            itemsize = obj.dtype.itemsize
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None
        if shape is None and int(np.prod(have, dtype=float)) * itemsize > self.max_bytes:
            raise self.error(f"dataset '{name}': shape {have} is far larger than the file "
                             f"(damaged file?)")
        try:
            raw = obj[()]
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None
        try:
            return np.asarray(raw, dtype=dtype)
        except (TypeError, ValueError, OverflowError) as exc:
            kind = np.dtype(dtype).name
            raise self.error(f"dataset '{name}': expected {kind} values ({exc})") from None

    def validation_array(self, name: str) -> np.ndarray:
        """A numeric array, or a str array for a dataset of strings."""
        import h5py

        obj = self.get(name, h5py.Dataset)
        try:
            if obj is not None and h5py.check_string_dtype(obj.dtype) is not None:
                size = int(np.prod(obj.shape or (), dtype=float))
                if size * obj.dtype.itemsize > self.max_bytes:
                    raise self.error(f"dataset '{name}': shape {obj.shape} is far larger than "
                                     f"the file (damaged file?)")
                return np.asarray(obj.asstr("utf-8")[()], dtype=str)
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None
        return self.dataset(name, dtype=None)

    def attr(self, obj, key: str, kind: type, attrs=None):
        """Attribute ``key`` of ``obj`` as ``kind``; ``attrs`` is ``obj.attrs`` if already at hand."""
        self.where = f"attribute '{key}' of '{obj.name}'"
        try:
            attrs = obj.attrs if attrs is None else attrs
            try:
                value = attrs[key]
            except KeyError:
                if key in attrs:  # present but unreadable
                    raise
                raise self.error(f"missing attribute '{key}' of '{obj.name}'") from None
        except H5_ERRORS as exc:
            raise self.corrupt(exc) from None
        try:
            if kind is str:
                return value.decode("utf-8") if isinstance(value, bytes) else str(value)
            if kind is int:
                if np.ndim(value) != 0 or not float(value).is_integer():
                    raise ValueError("not an integer")
                return int(value)
            if np.ndim(value) != 0:
                raise ValueError("not a scalar")
            return float(value)
        except (TypeError, ValueError, OverflowError, UnicodeDecodeError):
            raise self.error(f"attribute '{key}' of '{obj.name}': expected {kind.__name__}, "
                             f"got {value!r}") from None

    def taylor(self, name: str, label: str, nq: int) -> Taylor:
        g = self.group(name)
        attrs = g.attrs
        a = {key: self.attr(g, key, int, attrs) for key in _TAYLOR_ATTRS}
        if a["order"] not in (0, 1):
            raise self.error(f"'{name}': order must be 0 or 1, got {a['order']}")
        if a["nq"] != nq:
            raise self.error(f"'{name}': nq = {a['nq']}, but refmod has {nq} modes (ielastq)")
        if min(a["nrow"], a["ncol"]) < 0:
            raise self.error(f"'{name}': (nrow, ncol) = ({a['nrow']}, {a['ncol']}) is negative")
        shape = (a["nrow"], a["ncol"])
        try:
            m0 = self.dataset(f"{name}/m0", shape=shape)
        except SIDFormatError as exc:
            if "does not match" not in exc.reason:
                raise
            raise self.error(f"{exc.reason.split(' does not match')[0]} does not match "
                             f"(nrow, ncol) = {shape}") from None
        m1 = self.dataset(f"{name}/m1", shape=shape + (nq,)) if a["order"] == 1 else None
        try:
            return Taylor(m0, a["nq"], m1, a["structure"], a["nqn"], label)
        except SIDValueError as exc:
            raise self.error(f"'{name}': {exc}") from None

    def read(self) -> SID:
        f = self.f
        if self.attr(f, "format", str) != FORMAT_NAME:
            raise self.error(f"attribute 'format' of '/' must be {FORMAT_NAME!r}")
        version = self.attr(f, "format_version", int)
        if version not in SUPPORTED_VERSIONS:
            raise self.error(f"unsupported format_version {version}; this reader knows "
                             f"{list(SUPPORTED_VERSIONS)}")
        refmod = self.group("refmod")
        mass = self.attr(refmod, "mass", float)
        ielastq = self.dataset("refmod/ielastq", dtype=object)
        if ielastq.ndim != 1:
            raise self.error(f"dataset 'refmod/ielastq': expected one name per mode (nq,), "
                             f"got shape {ielastq.shape}")
        try:
            ielastq = tuple(_to_str(s) for s in ielastq)
        except UnicodeDecodeError as exc:
            raise self.error(f"dataset 'refmod/ielastq': mode names are not UTF-8 ({exc})") from None
        nq = len(ielastq)
        frame = self.group("frame")
        nodes = []
        for key in sorted(self.keys(frame), key=_index_key):
            base = f"frame/{key}"
            g = self.group(base)
            name = self.attr(g, "name", str)
            terms = {t: self.taylor(f"{base}/{t}", t, nq) for t in NODE_TERMS[:4]}
            sigma = self.taylor(f"{base}/sigma", "sigma", nq) if self.has(g, "sigma") else None
            rframe = self.attr(g, "rframe", str)
            try:
                node = Node(name, **terms, sigma=sigma, rframe=rframe)
                node.check(nq)
            except SIDValueError as exc:
                raise self.error(f"'{base}': {exc}") from None
            nodes.append(node)
        body = {t: self.taylor(f"body/{t}", t, nq) for t in BODY_TERMS}
        surface = None
        if self.has(f, "surface"):
            points = self.dataset("surface/points")
            triangles = self.dataset("surface/triangles", dtype=np.int64)
            modes = self.dataset("surface/modes", shape=(nq,) + points.shape)
            try:
                surface = SurfaceMesh(points, triangles, modes)
            except SIDValueError as exc:
                raise self.error(f"'surface': {exc}") from None
        cases = []
        if self.has(f, "load_cases"):
            for key in sorted(self.keys(self.group("load_cases")), key=_index_key):
                base = f"load_cases/{key}"
                g = self.group(base)
                values = (self.attr(g, "name", str), self.attr(g, "kind", str),
                          self.dataset(f"{base}/matrix", shape=(nq, nq)),
                          self.attr(g, "node", str), self.attr(g, "component", int))
                try:
                    cases.append(LoadCase(*values))
                except SIDValueError as exc:
                    raise self.error(f"'{base}': {exc}") from None
        provenance = {}
        if self.has(f, "provenance"):
            g = self.group("provenance")
            provenance = {k: self.attr(g, k, str) for k in self.attr_names(g)}
        validation = {}
        if self.has(f, "validation"):
            g = self.group("validation")
            validation = {k: self.validation_array(f"validation/{k}") for k in self.keys(g)}
        name = self.attr(f, "name", str)
        comment = self.attr(f, "comment", str)
        try:
            return SID(mass, ielastq, tuple(nodes), **body, name=name, surface=surface,
                       load_cases=tuple(cases), provenance=provenance, validation=validation,
                       comment=comment)
        except SIDValueError as exc:
            raise self.error(str(exc)) from None


def _to_str(value) -> str:
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def _index_key(key: str) -> tuple[int, str]:
    return (int(key), key) if key.isdigit() else (-1, key)


def read(path: str | os.PathLike, *, gr_layout: str = "axis", ge_layout: str | None = None) -> SID:
    """Read a ``.sid.h5`` file (the layouts are ignored: HDF5 is always axis-grouped).

    Raises
    ------
    SIDFormatError
        Not an HDF5 SID file, an unknown ``format_version``, or a missing or
        malformed group, dataset or attribute (named in the message).
    FileNotFoundError
        If the file does not exist.
    """
    import h5py

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        f = h5py.File(p, "r")
    except H5_ERRORS as exc:
        raise SIDFormatError(f"not a readable HDF5 file ({exc})", path) from None
    reader = _Reader(f, str(path), p.stat().st_size)
    try:
        sid = reader.read()
    finally:
        try:
            f.close()
        except H5_ERRORS as exc:  # a damaged file can fail while its objects are released
            close_error = reader.corrupt(exc)
        else:
            close_error = None
    if close_error is not None:
        raise close_error
    return sid

"""HDF5 SID form: lossless round trips, strict reading, atomic writing."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from fembs_py.sid import SIDFormatError
from fembs_py.sid import h5 as sid_h5
from fembs_py.sid import sid_fem
from fembs_py.sid.io import read_sid, write_sid
from sid_helpers import assert_same_sid, modal_model, synthetic_sid


def _assert_same_extras(a, b):
    assert (a.surface is None) == (b.surface is None)
    if a.surface is not None:
        for key in ("points", "triangles", "modes"):
            x, y = getattr(a.surface, key), getattr(b.surface, key)
            assert x.dtype == y.dtype and np.array_equal(x, y), key
    assert len(a.load_cases) == len(b.load_cases)
    for x, y in zip(a.load_cases, b.load_cases):
        assert (x.name, x.kind, x.node, x.component) == (y.name, y.kind, y.node, y.component)
        assert np.array_equal(x.matrix, y.matrix)
    assert dict(a.provenance) == dict(b.provenance)
    assert a.validation.keys() == b.validation.keys()
    for key in a.validation:
        assert np.array_equal(a.validation[key], b.validation[key]), key


def test_h5_round_trip_is_bit_exact_on_shared_files(example_path, tmp_path):
    sid = read_sid(example_path)
    write_sid(tmp_path / "a.sid.h5", sid)
    back = read_sid(tmp_path / "a.sid.h5")
    assert_same_sid(sid, back)
    write_sid(tmp_path / "b.h5", back)
    assert_same_sid(sid, read_sid(tmp_path / "b.h5"))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_h5_round_trip_is_bit_exact_with_all_groups(seed, tmp_path):
    sid = synthetic_sid(seed, nq=2 + seed, n_nodes=3 + seed)
    write_sid(tmp_path / "x.sid.h5", sid)
    back = read_sid(tmp_path / "x.sid.h5")
    assert_same_sid(sid, back)
    _assert_same_extras(sid, back)
    assert back.node_names == sid.node_names and "iface 1" in back.node_names


@pytest.mark.parametrize("seed", [0, 5])
def test_h5_ascii_h5_keeps_twelve_digits(seed, tmp_path):
    sid = synthetic_sid(seed, nq=4, n_nodes=5)
    write_sid(tmp_path / "a.sid.h5", sid)
    write_sid(tmp_path / "b.SID_FEM", read_sid(tmp_path / "a.sid.h5"))
    write_sid(tmp_path / "c.sid.h5", read_sid(tmp_path / "b.SID_FEM"))
    back = read_sid(tmp_path / "c.sid.h5")
    # Each number is written with 12 significant digits: relative rounding <= 5e-12.
    assert_same_sid(sid, back, rtol=5e-12)
    assert back.node_names == sid.node_names
    # The ASCII form has no place for these; they are dropped, not garbled.
    assert back.surface is None and back.load_cases == () and not back.validation


def test_shared_files_through_h5_and_back_to_the_same_text(example_path, tmp_path):
    sid = read_sid(example_path)
    write_sid(tmp_path / "a.sid.h5", sid)
    write_sid(tmp_path / "a.sid_fem", read_sid(tmp_path / "a.sid.h5"))
    assert (tmp_path / "a.sid_fem").read_text() == sid_fem.format_sid(sid)
    # the files hold 12 digits already, so h5 -> ASCII -> h5 is exact for them
    write_sid(tmp_path / "b.sid.h5", read_sid(tmp_path / "a.sid_fem"))
    assert_same_sid(sid, read_sid(tmp_path / "b.sid.h5"))


def test_validation_table_with_labels(tmp_path):
    import dataclasses

    sid = synthetic_sid(0, nq=2)
    table = dict(sid.validation, case=np.array(["force:tip:x", "force:tip:y"]),
                 deflection_m=np.array([[1e-3, 2e-3], [1.01e-3, 1.98e-3]]))
    sid = dataclasses.replace(sid, validation=table)
    write_sid(tmp_path / "v.sid.h5", sid)
    back = read_sid(tmp_path / "v.sid.h5")
    assert back.validation["case"].tolist() == ["force:tip:x", "force:tip:y"]
    _assert_same_extras(sid, back)
    bad = dataclasses.replace(sid, validation={"x": np.array([{}, 1], dtype=object)})
    from fembs_py.sid import SIDValueError

    with pytest.raises(SIDValueError, match="validation array 'x' cannot be stored"):
        write_sid(tmp_path / "w.sid.h5", bad)
    assert not (tmp_path / "w.sid.h5").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.sid.h5"]


def test_layout_is_as_documented(tmp_path):
    path = tmp_path / "x.sid.h5"
    write_sid(path, synthetic_sid(0, nq=3))
    with h5py.File(path) as f:
        assert f.attrs["format"] == b"SID" and f.attrs["format_version"] == 1
        assert f["body/Gr/m0"].shape == (3, 9) and f["body/Oe/m1"].shape == (3, 6, 3)
        assert f["body/Ke"].attrs["structure"] == 2
        assert f["frame/0001"].attrs["name"].decode("utf-8") == "iface 1"
        assert f["frame/0001/phi/m0"].shape == (3, 3)
        assert f["surface/modes"].shape[0] == 3
        assert set(f["validation"]) == {"frequency_full_hz", "frequency_reduced_hz"}
        assert f["provenance"].attrs["tool"] == b"tests"
        # checksums: Fletcher-32 on every dataset, the 1.10 format for the metadata
        assert f["body/Ke/m0"].fletcher32 and f["surface/modes"].fletcher32
        assert f.id.get_create_plist().get_version()[0] >= 2  # superblock with checksum


def _edit(path, action):
    with h5py.File(path, "a") as f:
        action(f)


@pytest.mark.parametrize("action, match", [
    (lambda f: f.attrs.__setitem__("format_version", 7), r"unsupported format_version 7"),
    (lambda f: f.attrs.__delitem__("format_version"), r"missing attribute 'format_version' of '/'"),
    (lambda f: f.__delitem__("body/Ke/m0"), r"missing dataset 'body/Ke/m0'"),
    (lambda f: f.__delitem__("frame/0001/AP"), r"missing group 'frame/0001/AP'"),
    (lambda f: f["body/Me"].attrs.__setitem__("nrow", 5), r"dataset 'body/Me/m0': shape \(3, 3\) "
                                                           r"does not match \(nrow, ncol\) = \(5, 3\)"),
    (lambda f: f["refmod"].attrs.__setitem__("mass", -1.0), r"refmod.mass must be positive"),
    (lambda f: (f.__delitem__("body/Ct/m0"), f["body/Ct"].create_dataset("m0", data=np.zeros((2, 3)))),
     r"body/Ct/m0': shape \(2, 3\)"),
])
def test_bad_h5_files_name_the_dataset(tmp_path, action, match):
    path = tmp_path / "x.sid.h5"
    write_sid(path, synthetic_sid(0, nq=3))
    _edit(path, action)
    with pytest.raises(SIDFormatError, match=match) as info:
        read_sid(path)
    assert str(info.value).startswith(str(path))


def test_not_an_hdf5_file(tmp_path):
    path = tmp_path / "x.sid.h5"
    path.write_text("3 3 :No. nodes, No. modes:\n")
    with pytest.raises(SIDFormatError, match="not a readable HDF5 file"):
        read_sid(path)
    with pytest.raises(FileNotFoundError):
        read_sid(tmp_path / "absent.sid.h5")


class _Boom(RuntimeError):
    pass


@pytest.mark.parametrize("suffix", [".sid.h5", ".SID_FEM"])
def test_failed_write_leaves_no_file(tmp_path, monkeypatch, suffix):
    sid = synthetic_sid(1, nq=2)
    if suffix == ".sid.h5":
        real = sid_h5._write_taylor
        calls = []

        def failing(group, name, t):  # fail after part of the file is written
            calls.append(name)
            if len(calls) > 5:
                raise _Boom("disk full")
            real(group, name, t)

        monkeypatch.setattr(sid_h5, "_write_taylor", failing)
    else:
        real_open = open

        class HalfFile:
            def __init__(self, *a, **k):
                self.fh = real_open(*a, **k)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.fh.close()

            def write(self, text):
                self.fh.write(text[: len(text) // 2])
                raise _Boom("disk full")

        monkeypatch.setattr(sid_fem, "open", HalfFile, raising=False)
    target = tmp_path / f"body{suffix}"
    with pytest.raises(_Boom):
        write_sid(target, sid)
    assert list(tmp_path.iterdir()) == []
    # An existing file survives a failed overwrite untouched.
    monkeypatch.undo()
    write_sid(target, sid)
    before = target.read_bytes()
    monkeypatch.setattr(sid_fem, "format_sid", lambda *a, **k: (_ for _ in ()).throw(_Boom()))
    monkeypatch.setattr(sid_h5, "_write_file", lambda *a, **k: (_ for _ in ()).throw(_Boom()))
    with pytest.raises(_Boom):
        write_sid(target, sid)
    assert target.read_bytes() == before and list(tmp_path.iterdir()) == [target]


def test_written_file_has_normal_permissions(tmp_path):
    import os
    import stat

    path = tmp_path / "x.sid_fem"
    write_sid(path, synthetic_sid(0, extras=False))
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


def test_deleting_any_object_or_attribute_reads_or_raises_format_error(tmp_path):
    # Systematic: every group, dataset and attribute of a full file, removed in turn.
    import shutil

    from fembs_py.sid import SID

    src = tmp_path / "full.sid.h5"
    write_sid(src, synthetic_sid(3, nq=2, n_nodes=2))
    with h5py.File(src) as f:
        objects, attrs = [], [("/", k) for k in f.attrs]
        f.visititems(lambda name, obj: objects.append(name))
        for name in objects:
            attrs += [(name, k) for k in f[name].attrs]
    outcomes = {"read": 0, "rejected": 0}
    work = tmp_path / "work.sid.h5"
    for kind, item in [("object", o) for o in objects] + [("attr", a) for a in attrs]:
        shutil.copyfile(src, work)
        with h5py.File(work, "a") as f:
            if kind == "object":
                del f[item]
            else:
                del f[item[0]].attrs[item[1]]
        try:
            assert isinstance(read_sid(work), SID)
            outcomes["read"] += 1
        except SIDFormatError as exc:
            assert str(exc).startswith(str(work)), exc
            outcomes["rejected"] += 1
    # only the optional groups (surface, load cases, provenance, validation and
    # their contents, node sigma) may go missing without an error
    assert outcomes["rejected"] > 3 * outcomes["read"] > 0


@pytest.mark.parametrize("action, match", [
    (lambda f: f["load_cases/0000/matrix"].__setitem__((0, 0), np.nan),
     r"'load_cases/0000': load case 'force:tip:x': matrix has non-finite values \(first at row 1, "
     r"column 1: nan\)"),
    (lambda f: f["load_cases/0000"].attrs.__setitem__("kind", -7),
     r"'load_cases/0000': load case 'force:tip:x': kind must be one of node_force, node_moment, "
     r"centrifugal, acceleration, got '-7'"),
    (lambda f: f["load_cases/0000"].attrs.__setitem__("node", "garbage"),
     r"load case 'force:tip:x': no SID node 'garbage' to load"),
    (lambda f: f["load_cases/0001"].attrs.__setitem__("component", 9),
     r"'load_cases/0001': load case 'centrifugal:w1w2': component of a 'centrifugal' case must be "
     r"an integer 0..5, got 9"),
    (lambda f: f["frame/0000/AP/m0"].__setitem__((), np.zeros((3, 3))),
     r"'frame/0000': node '\S+'.AP: the node orientation must be a rotation matrix"),
])
def test_bad_load_cases_and_orientations_are_rejected_when_read(tmp_path, action, match, capsys):
    # These used to pass read_sid and `fembs info --check`; flexsim then failed at t = 0.
    # The file is rewritten without checksums so that the edit is the only damage.
    from cli.fembs import main

    path = tmp_path / "x.sid.h5"
    write_sid(path, synthetic_sid(0, nq=3))
    with h5py.File(path, "a") as f:
        for name in ("load_cases/0000/matrix", "frame/0000/AP/m0"):
            data = f[name][()]
            del f[name]
            f.create_dataset(name, data=data)
    _edit(path, action)
    with pytest.raises(SIDFormatError, match=match) as info:
        read_sid(path)
    assert str(info.value).startswith(f"{path}: ")
    assert main(["info", "--check", str(path)]) == 1
    assert capsys.readouterr().err == f"fembs: error: {info.value}\n"
    # flexsim stops at loading, naming the SID file, instead of failing at t = 0
    from flexsim.errors import ModelFileError
    from flexsim.model import load_model

    with pytest.raises(ModelFileError, match=r"\[bodies.rod.sid\]: cannot read the SID file ") as run:
        load_model(modal_model(tmp_path, "x.sid.h5"))
    assert str(run.value).endswith(str(info.value))


def test_files_of_the_earlier_layout_still_read(tmp_path, monkeypatch):
    # Before the checksummed layout: HDF5 "earliest" format, variable-length strings,
    # no Fletcher-32. Such files (e.g. examples/engine/piston_rod.sid.h5) must still read.
    import fembs_py.sid.h5 as h5mod

    def vlen_attr(obj, key, value):
        obj.attrs[key] = value

    def vlen_strings(values):
        return np.array([str(v) for v in values], dtype=h5py.string_dtype()).reshape(np.shape(values))

    monkeypatch.setattr(h5mod, "LIBVER", ("earliest", "v110"))
    monkeypatch.setattr(h5mod, "_set_str", vlen_attr)
    monkeypatch.setattr(h5mod, "_strings", vlen_strings)
    monkeypatch.setattr(h5mod, "_create",
                        lambda g, name, data, **kw: g.create_dataset(name, data=data, **kw))
    sid = synthetic_sid(2, nq=3)
    path = tmp_path / "old.sid.h5"
    write_sid(path, sid)
    with h5py.File(path) as f:
        assert f.id.get_create_plist().get_version()[0] == 0 and not f["body/Ke/m0"].fletcher32
        assert h5py.check_string_dtype(f["refmod/ielastq"].dtype).length is None  # variable length
    monkeypatch.undo()
    back = read_sid(path)
    assert_same_sid(sid, back)
    assert back.provenance == sid.provenance and back.load_cases[0].node == sid.load_cases[0].node
    np.testing.assert_array_equal(back.validation["frequency_full_hz"],
                                  sid.validation["frequency_full_hz"])

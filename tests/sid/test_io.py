"""The suffix registry of read_sid / write_sid."""

from __future__ import annotations

import pytest

from fembs_py.sid import SIDFormatError
from fembs_py.sid.io import format_of, read_sid, write_sid
from sid_helpers import assert_same_sid, shared_file, synthetic_sid


@pytest.mark.parametrize("name, fmt", [
    ("a.sid.h5", "h5"), ("a.h5", "h5"), ("A.SID.H5", "h5"),
    ("a.sid_fem", "sid_fem"), ("a.SID_FEM", "sid_fem"), ("dir.x/b.Sid_Fem", "sid_fem"),
])
def test_format_from_suffix(name, fmt):
    assert format_of(name).name == fmt


def test_unknown_suffix_is_a_format_error(tmp_path):
    with pytest.raises(SIDFormatError, match=r"x\.sid: unknown SID file type; expected a name "
                                             r"ending in one of \.sid\.h5, \.h5, \.sid_fem"):
        read_sid(tmp_path / "x.sid")
    with pytest.raises(SIDFormatError, match="unknown SID file type"):
        write_sid(tmp_path / "x.txt", synthetic_sid(0, extras=False))
    assert list(tmp_path.iterdir()) == []


def test_gr_layout_option(tmp_path):
    with pytest.raises(SIDFormatError,
                       match=r"gr_layout must be one of \('axis', 'mode', 'auto'\), got 'modes'"):
        read_sid(shared_file("example.sid_fem"), gr_layout="modes")
    sid = read_sid(shared_file("five_node_model.sid_fem"))
    write_sid(tmp_path / "m.sid_fem", sid, gr_layout="mode")
    assert_same_sid(sid, read_sid(tmp_path / "m.sid_fem", gr_layout="mode"))
    # HDF5 is always axis-grouped; the option does not apply to it
    write_sid(tmp_path / "m.sid.h5", sid)
    assert_same_sid(sid, read_sid(tmp_path / "m.sid.h5", gr_layout="mode"))


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_sid(tmp_path / "absent.SID_FEM")


def test_the_format_registry_is_read_by_the_commands_and_the_default_output():
    from cli.fembs_reduce import add_arguments
    from fembs_py.reduction.pipeline import default_output
    from fembs_py.sid.io import format_named, formats

    names = [f.name for f in formats()]
    assert names == ["h5", "sid_fem"]
    for fmt in formats():
        out = default_output("parts/rod.msh", fmt.name)
        assert format_of(out) == fmt and out.parent.name == "parts"
    assert format_named("sid_fem").label == "FEMBS ASCII"
    with pytest.raises(SIDFormatError, match="unknown SID format 'vtk'; expected one of h5, sid_fem"):
        format_named("vtk")
    import argparse

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    action = next(a for a in parser._actions if a.dest == "format")
    assert list(action.choices) == names

"""``fembs_py.reduce`` and the top-level SID functions: the same SID as ``fembs reduce``, bit for bit."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import fembs_py
from cli.fembs import main
from fembs_py.errors import FembsError
from fembs_py.sid.errors import SIDFormatError

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sid"))
from sid_helpers import assert_same_sid  # noqa: E402


def h5_datasets(path: Path) -> dict[str, np.ndarray]:
    """Every dataset of an HDF5 file by name."""
    import h5py

    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def assert_same_files(a: Path, b: Path) -> None:
    da, db = h5_datasets(a), h5_datasets(b)
    assert sorted(da) == sorted(db)
    for name in da:
        assert np.array_equal(da[name], db[name]), name


@pytest.mark.parametrize("argv, kwargs", [
    ([], {}),  # the defaults: 10 free-free modes, rbe2, validated
    (["--frame", "root", "--modes", "4", "--coupling", "rbe3", "--damping", "0.02", "--nodes", "3",
      "--no-surface"],
     {"frame": "root", "modes": 4, "coupling": "rbe3", "damping": 0.02, "nodes": 3, "surface": False}),
    (["--fmax", "800", "--frm", "tip:x,y", "--geometric-stiffness", "--no-validate"],
     {"fmax": 800.0, "frm": ["tip:x,y"], "geometric_stiffness": True, "validate": False}),
])
def test_reduce_gives_the_sid_of_the_command(bar_msh, tmp_path, argv, kwargs):
    cli_out = tmp_path / "cli.sid.h5"
    assert main(["reduce", str(bar_msh), "-o", str(cli_out)] + argv) == 0
    before = sorted(tmp_path.iterdir())
    result = fembs_py.reduce(bar_msh, **kwargs)
    assert sorted(tmp_path.iterdir()) == before  # no output= : nothing written
    assert_same_sid(result.sid, fembs_py.read_sid(cli_out))  # rtol 0: bit for bit
    assert (result.validation is None) == ("--no-validate" in argv)
    api_out = tmp_path / "api.sid.h5"
    fembs_py.reduce(bar_msh, output=api_out, **kwargs)
    assert_same_files(api_out, cli_out)  # every dataset of the two files, bit for bit


def test_validation_table_is_returned(bar_msh):
    result = fembs_py.reduce(bar_msh, modes=3, frame="root")
    rep = result.validation
    assert len(rep.f_full) == 3 and result.sid.nq == 3
    # the reduced clamped-free frequencies against the full FE model: CB with the default interior
    # basis converges to 1e-3 for the lowest modes of this bar (test_fembs_reduce checks the same)
    assert np.max(np.abs(rep.frequency_error)) < 1e-3
    np.testing.assert_allclose(result.sid.eigenfrequencies(), rep.f_reduced, rtol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"fmax": -1.0}, r"fmax= must be a positive, finite frequency in Hz, got -1.0"),
    ({"modes": 0}, r"modes= must be a positive number of modes, got 0"),
    ({"modes": 3, "fmax": 100.0}, r"give modes= or fmax=, not both"),
    ({"damping": 2.0}, r"damping= is a modal damping ratio zeta"),
    ({"nodes": -1}, r"nodes= must be a count >= 0"),
    ({"fixed_modes": 0}, r"fixed_modes= must be a positive number of interior vectors"),
    ({"cutoff": 100.0}, r"cutoff= needs frm= INTERFACE\[:DIRS\]"),
    ({"coupling": "rbe9"}, r"rbe9"),
    ({"frame": "hub"}, r"unknown frame 'hub'"),
])
def test_reduce_errors_name_the_option(bar_msh, kwargs, match):
    with pytest.raises(FembsError, match=match):
        fembs_py.reduce(bar_msh, **kwargs)


def test_reduce_refuses_a_missing_mesh_and_a_bad_output_before_work(bar_msh, tmp_path):
    with pytest.raises(FembsError, match=r"nope.msh"):
        fembs_py.reduce(tmp_path / "nope.msh")
    with pytest.raises(SIDFormatError, match=r"rod.txt: unknown SID file type"):
        fembs_py.reduce(bar_msh, output=tmp_path / "rod.txt")
    assert not (tmp_path / "rod.txt").exists()


def test_top_level_sid_functions(bar_msh, tmp_path):
    sid = fembs_py.reduce(bar_msh, modes=2, validate=False).sid
    for name in ("rod.sid.h5", "rod.SID_FEM"):
        fembs_py.write_sid(tmp_path / name, sid)
        back = fembs_py.read_sid(tmp_path / name)
        assert back.nq == 2 and back.node_names == sid.node_names
        assert fembs_py.check_sid(tmp_path / name).ok
    assert_same_sid(fembs_py.read_sid(tmp_path / "rod.sid.h5"), sid)  # HDF5 keeps every bit
    report = fembs_py.check_sid(sid)
    assert report.ok and not report.failed


def test_command_takes_the_functions_defaults():
    """``fembs reduce`` and ``fembs_py.reduce``: one set of defaults (the command line's come from it)."""
    import argparse
    import inspect

    from cli.fembs_reduce import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["m.msh"])
    from fembs_py.api import reduce

    defaults = inspect.signature(reduce).parameters
    for name in ("modes", "fmax", "frame", "geometric_stiffness", "material", "units", "nodes", "damping",
                 "order", "fixed_modes", "cutoff", "frm_shift"):
        assert getattr(args, name) == defaults[name].default, name
    assert list(args.frm) == list(defaults["frm"].default) and args.coupling == []  # [] = rbe2, as "rbe2"
    assert args.no_validate is not defaults["validate"].default and args.no_surface is not defaults["surface"].default


def test_command_names_flags_in_its_messages(bar_msh, capsys):
    assert main(["reduce", str(bar_msh), "--fmax", "-5"]) != 0
    assert "--fmax must be a positive, finite frequency in Hz, got -5.0" in capsys.readouterr().err

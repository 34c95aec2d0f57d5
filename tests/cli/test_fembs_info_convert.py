"""``fembs info`` and ``fembs convert`` through the command-line entry point."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cli.fembs import main

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "sid_examples"


def _shared(name: str) -> Path:
    path = SHARED / name
    if not path.is_file():
        pytest.skip(f"shared SID example {path} is not available (needs ../shared beside the repo)")
    return path


def test_info_summary(capsys):
    path = _shared("five_node_model.sid_fem")
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "mass:            778.471 kg" in out
    assert re.search(r"centre of mass:\s+3\.10231\s+0\s+0\s+m", out)
    # J33 = 1.09244e4 kg m^2 as written in the file (J = [11 22 33 12 13 23])
    assert re.search(r"-4\.85084\s+-0\.815742\s+10924\.4", out)
    assert "modes:           2" in out
    assert re.search(r"1\s+49\.6395\s+Eigen Mode    7", out)
    assert re.search(r"2523\s+0\.446999\s+0\s+0", out) and "nodes:           5" in out


def test_info_check_passes_on_fembs_file(capsys):
    assert main(["info", "--check", str(_shared("example_all_ev.sid_fem"))]) == 0
    out = capsys.readouterr().out
    assert "consistency check (relative tolerance 1e-09)" in out
    assert re.search(r"^Ge/Cr\s+\S+\s+\S+\s+ok", out, re.M)
    assert "all applicable relations hold" in out


def test_info_check_fails_on_wrong_dialect(capsys):
    # Axis-grouped Gr read as mode-grouped: J1_k = sym(Gr_k) no longer holds.
    assert main(["info", "--check", "--gr-layout", "mode",
                 str(_shared("five_node_model.sid_fem"))]) == 1
    out = capsys.readouterr().out
    assert re.search(r"^J/Gr\s+\S+\s+\S+\s+FAILED", out, re.M) and "FAILED: " in out


def test_bad_file_gives_one_line_and_exit_1(tmp_path, capsys):
    src = _shared("example.sid_fem").read_text().splitlines()
    src[4] = src[4].replace("3.92500000000D-01", "heavy")
    bad = tmp_path / "bad.SID_FEM"
    bad.write_text("\n".join(src) + "\n")
    assert main(["info", str(bad)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (f"fembs: error: {bad}:5: refmod.mass: expected a number, "
                            f"found 'heavy'\n")


def test_missing_file_and_unknown_suffix(tmp_path, capsys):
    assert main(["info", str(tmp_path / "none.sid.h5")]) == 1
    assert capsys.readouterr().err.startswith("fembs: error: ")
    assert main(["info", str(tmp_path / "x.txt")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown SID file type" in err


def test_convert_round_trip(tmp_path, capsys):
    src = _shared("example.sid_fem")
    h5 = tmp_path / "body.sid.h5"
    back = tmp_path / "back.SID_FEM"
    assert main(["convert", str(src), str(h5)]) == 0
    assert main(["convert", str(h5), str(back)]) == 0
    assert "wrote" in capsys.readouterr().out
    again = tmp_path / "again.sid_fem"
    assert main(["convert", str(back), str(again)]) == 0
    assert back.read_bytes() == again.read_bytes()
    assert main(["info", str(h5)]) == 0
    assert "(HDF5)" in capsys.readouterr().out


def test_convert_refuses_unknown_output_before_writing(tmp_path, capsys):
    assert main(["convert", str(_shared("example.sid_fem")), str(tmp_path / "out.xyz")]) == 1
    assert "unknown SID file type" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_info_on_singular_mass_matrix_still_summarizes(tmp_path, capsys):
    src = _shared("five_node_model.sid_fem").read_text()
    start = src.index("           Me ")
    block = src[start:src.index("end Me", start)]
    bad = tmp_path / "zero_me.sid_fem"
    bad.write_text(src.replace(block, block.replace(" 1.00000000000D+00", " 0.00000000000D+00")))
    assert main(["info", str(bad)]) == 0
    out = capsys.readouterr().out
    assert "no frequencies: Me is not positive definite" in out and "nan" in out


def test_info_on_h5_with_extras(tmp_path, capsys):
    import dataclasses

    import numpy as np

    from fembs_py.sid import LoadCase, read_sid, write_sid

    sid = read_sid(_shared("five_node_model.sid_fem"))
    sid = dataclasses.replace(sid, provenance={"tool": "fembs 0.1.0"},
                              load_cases=(LoadCase("force:2519:x", "node_force", np.eye(2), "2519"),),
                              validation={"frequency_full_hz": np.array([49.6, 63.4])})
    path = tmp_path / "body.sid.h5"
    write_sid(path, sid)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "(HDF5)" in out and "1 load cases" in out and "validation table (frequency_full_hz)" in out
    assert "  tool: fembs 0.1.0" in out

"""``fembs reduce --basis hcb --fixed-modes N`` and the mode-count / fmax limits, end to end."""

import re

import pytest

from cli.fembs import main
from fembs_py.sid.check import check_consistency
from fembs_py.sid.io import read_sid


@pytest.fixture(scope="module")
def bar(tmp_path_factory):
    path = tmp_path_factory.mktemp("basis") / "bar.msh"
    assert main(["mesh", "bar", "-o", str(path), "--size", "0.05"]) == 0
    return path


def test_hcb_gives_6_plus_n_coordinates(bar, tmp_path, capsys):
    out = tmp_path / "hcb.sid.h5"
    assert main(["reduce", str(bar), "--frame", "root", "--basis", "hcb", "--fixed-modes", "8", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "CB basis (hcb) 12 constraint + 8 fixed-interface modes" in text
    sid = read_sid(out)
    assert sid.nq == 14 and sid.provenance["basis"] == "hcb" and sid.provenance["modes"] == "all"
    assert check_consistency(sid).ok
    # the static constraint modes make the interface deflections exact (full FE: 1e-8)
    assert max(abs(e) for e in sid.validation["static_rel_error"]) < 1e-8


@pytest.mark.parametrize("argv,message", [
    (["--basis", "hcb"], "--basis hcb needs --fixed-modes N"),
    (["--basis", "hcb", "--fixed-modes", "8", "--modes", "20", "--frame", "root"],
     "--modes 20: the HCB basis .* gives at most 14 elastic modes"),
    (["--modes", "100000"], "--modes 100000: this mesh with the krylov basis .* gives at most \\d+ elastic modes"),
    (["--fmax", "1e9"], "fmax = 1e\\+09 Hz is above the highest frequency this FE model resolves \\(~[0-9.e+]+ Hz"),
])
def test_limits_are_one_line_errors(bar, tmp_path, capsys, argv, message):
    capsys.readouterr()
    out = tmp_path / "x.sid.h5"
    assert main(["reduce", str(bar), "--no-validate", "-o", str(out), *argv]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert re.search(message, err[0]), err[0]
    assert not out.exists()

"""``fembs reduce`` on decks from other FE codes: --units, --coupling NAME=KIND, the summary."""

from pathlib import Path

import numpy as np
import pytest

from cli.fembs import main
from fembs_py.sid.io import read_sid

MESHES = Path(__file__).resolve().parents[2] / "meshes"


@pytest.mark.parametrize("deck", ["block_mm.inp", "block_mm.bdf"])
def test_reduce_hand_deck_in_mm(deck, tmp_path, capsys):
    out = tmp_path / "block.sid.h5"
    capsys.readouterr()
    assert main(["reduce", str(MESHES / deck), "--units", "mm-t-s", "--modes", "4", "--frame", "root",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "9 element(s) reoriented (read in mm-t-s, SI here)" in text
    assert "coupling  root=rbe2,tip=rbe3" in text
    sid = read_sid(out)
    # 30 x 10 x 10 mm of steel (7850 kg/m^3) in kg: the SID is SI whatever the deck's units
    assert sid.mass == pytest.approx(3e-6 * 7850.0, rel=1e-12)
    # frame at the root reference node (0, 5, 5) mm: the tip reference node (30, 5, 5) mm is 0.03 m along x
    np.testing.assert_allclose(sid.node("tip").origin.m0.ravel(), [0.03, 0.0, 0.0], atol=1e-15)
    assert sid.provenance["units"] == "mm-t-s" and sid.provenance["coupling"] == "root=rbe2,tip=rbe3"
    capsys.readouterr()
    # fembs validate reads the deck in the units stored in the SID
    assert main(["validate", str(MESHES / deck), str(out)]) == 0
    assert "eigenfrequencies within 0.001: yes" in capsys.readouterr().out


def test_coupling_per_interface_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "b.sid.h5"
    assert main(["reduce", str(MESHES / "block_mm.inp"), "--units", "mm-t-s", "--modes", "4", "--no-validate",
                 "--coupling", "rbe3", "--coupling", "tip=rbe2", "-o", str(out)]) == 0
    assert "coupling  rbe2, interfaces root, tip" in capsys.readouterr().out  # root from the deck, tip given
    capsys.readouterr()
    assert main(["reduce", str(MESHES / "block_mm.inp"), "--units", "mm-t-s", "--no-validate",
                 "--coupling", "tip=rbe5", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "unknown coupling 'tip=rbe5'; expected rbe2, rbe3 or INTERFACE=rbe2|rbe3" in err and "Traceback" not in err
    assert main(["reduce", str(MESHES / "block_mm.inp"), "--units", "mm-t-s", "--no-validate",
                 "--coupling", "hub=rbe3", "-o", str(out)]) == 1
    assert "no interface 'hub'" in capsys.readouterr().err


def test_units_and_truncated_deck_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):  # argparse refuses a unit system it does not list
        main(["reduce", str(MESHES / "block_mm.inp"), "--units", "furlong"])
    assert "invalid choice: 'furlong'" in capsys.readouterr().err
    lines = (MESHES / "block_mm.bdf").read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("CTETRA,33"))
    (tmp_path / "cut.bdf").write_text("\n".join(lines[:k] + ["CTETRA,33,1,9,13"]) + "\n")
    assert main(["reduce", str(tmp_path / "cut.bdf"), "--units", "mm-t-s", "--no-validate"]) == 1
    err = capsys.readouterr().err
    assert f"cut.bdf:{k + 1}: CTETRA 33 has 2 grid(s)" in err and "looks truncated" in err
    assert "Traceback" not in err

"""``flexsim fmu``: one clear line and exit code 2 for bad input; an FMU for a good model."""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path

import pytest

from cli.flexsim import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "flexsim" / "control"))
from control_helpers import arm_model  # noqa: E402

pytest.importorskip("pythonfmu", reason="the test extra installs pythonfmu")

FORCES = """
[forces.ext]
type = "torque"
body = "arm"
direction = [0.0, 0.0, 1.0]
function = { type = "input", name = "tau", default = 0.0 }
"""


def test_fmu_command_writes_the_archive(tmp_path, capsys):
    model = arm_model(tmp_path, FORCES + '\n[fmu]\noutputs = ["joints.motor.position"]\n')
    out = tmp_path / "out" / "arm.fmu"
    assert main(["fmu", str(model), "-o", str(out)]) == 0
    assert "FMI 2.0 co-simulation FMU" in capsys.readouterr().out
    names = zipfile.ZipFile(out).namelist()
    assert "modelDescription.xml" in names and "resources/model/arm.toml" in names
    assert not list(out.parent.glob(".*part*"))  # no temporary file left


def test_fmu_command_without_fmu_table(tmp_path, capsys):
    model = arm_model(tmp_path, FORCES)
    code = main(["fmu", str(model), "-o", str(tmp_path / "arm.fmu")])
    err = capsys.readouterr().err
    assert code != 0 and "no [fmu] table" in err and "Traceback" not in err
    assert not (tmp_path / "arm.fmu").exists()

"""``[outputs] study_t_end``: the end time the studies use by default."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest
from fake_runner import FakeRunner, adaptive

from flexsim.errors import ModelFileError
from flexsim.model.loader import load_model
from flexsim.studies.precision import precision_study, study_end_time

ROOT = Path(__file__).resolve().parents[3]


def _model(tmp_path, line: str) -> Path:
    text = (ROOT / "examples" / "slider_crank" / "model.toml").read_text()
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("study_t_end")) + "\n"
    p = tmp_path / "model.toml"
    p.write_text(text.replace("plot = true\n", f"plot = true\n{line}\n", 1))
    return p


def test_model_file_key(tmp_path):
    assert load_model(_model(tmp_path, "study_t_end = 2.5")).outputs.study_t_end == 2.5
    assert load_model(_model(tmp_path, "")).outputs.study_t_end is None
    # beyond t_end (a variant that shortens the run) the studies stop at t_end
    long = load_model(_model(tmp_path, "study_t_end = 20.0"))
    assert study_end_time(long, None) == long.simulation.t_end == 10.0
    with pytest.raises(ModelFileError, match=r"study_t_end"):
        load_model(_model(tmp_path, "study_t_end = -1.0"))


def test_shipped_scenes_name_their_study_span():
    """The long scenes' studies run a part that shows their physics (examples/*/model.toml)."""
    got = {s: load_model(ROOT / "examples" / s / "model.toml").outputs.study_t_end
           for s in ("slider_crank", "helicopter_rotor", "engine", "beam_buckling")}
    assert got == {"slider_crank": 5.0, "helicopter_rotor": 6.0, "engine": 0.25, "beam_buckling": None}


def test_precision_study_runs_to_the_model_files_study_end_time(tmp_path):
    model = SimpleNamespace(outputs=SimpleNamespace(study_t_end=0.5), simulation=SimpleNamespace(t_end=1.0))
    runner = FakeRunner()
    study = precision_study(model, integrators=["a"], tolerances=[1e-3], runner=runner, reference="a",
                            reference_tolerance=1e-9, adaptive=adaptive, name="fake")
    assert {s.t_end for s in runner.calls} == {0.5} and study.t_end == 0.5
    # an explicit end time wins; a model without one keeps its own (None: the runner's default)
    assert study_end_time(model, 0.2) == 0.2 and study_end_time(SimpleNamespace(), None) is None

"""Bad input to ``flexsim``: one clear line naming the file, key or option; no partial output.

Each test is a regression test of a case that used to fail late, name a temporary file, or
pass silently (see the helper report of the bad-input pass). Models are the rigid twin of
the slider crank with short end times, so the whole file runs in a few seconds.
"""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

import flexsim
from cli.flexsim import main
from flexsim.errors import FlexsimError

RIGID = Path(__file__).resolve().parents[2] / "examples" / "slider_crank" / "model_rigid.toml"


def rigid_text(t_end: float = 0.05) -> str:
    text = RIGID.read_text()
    assert "t_end = 10.0" in text and "plot = true" in text
    return text.replace("t_end = 10.0", f"t_end = {t_end}").replace("plot = true", "plot = false")


def write(tmp_path: Path, text: str, name: str = "model.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("flexsim: error: ")
    return lines[0]


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith((".part", ".tmp")))


# ------------------------------------------------------------------ integrator options
@pytest.mark.parametrize("options, key, expected", [
    ("rho_inf = 3.0", "simulation.options.rho_inf", "spectral radius in [0, 1], got 3.0"),
    ("rho_inf = -0.1", "simulation.options.rho_inf", "spectral radius in [0, 1], got -0.1"),
    ("h_min = 1.0\nh_max = 0.01", "simulation.options.h_min", "is larger than 'h_max'"),
    ("h_max = -1.0", "simulation.options.h_max", "a positive step in s"),
])
def test_option_out_of_range_is_a_load_error(tmp_path, capsys, options, key, expected):
    """Used to load and then fail the run at t = 0 with a message naming no file or key."""
    # [simulation.options] must follow [simulation]; put it before the first body
    text = rigid_text().replace("[bodies.crank]", f"[simulation.options]\n{options}\n\n[bodies.crank]", 1)
    model = write(tmp_path, text)
    assert main(["run", str(model), "--no-plot"]) == 1
    line = one_error_line(capsys)
    assert str(model) in line and f"[{key}]" in line and expected in line
    assert not (tmp_path / "model.results.h5").exists() and not leftovers(tmp_path)


def test_api_options_out_of_range(tmp_path):
    model = flexsim.load(write(tmp_path, rigid_text()))
    with pytest.raises(FlexsimError, match=r"option 'rho_inf': expected a spectral radius in \[0, 1\], got -1"):
        model.run(tmp_path / "r.h5", options={"rho_inf": -1.0}, plot=False)
    assert not list(tmp_path.glob("r.h5*"))


# ------------------------------------------------------------------ initial conditions
def test_inconsistent_initial_value_is_not_silent(tmp_path, capsys):
    """The slide's displacement follows from the driven crank (3 m at t = 0): a value of 10 m
    used to be dropped without a word, then only warned about; now the run fails at t = 0
    with a line naming the joint, the value and what the other joints give (issue 13 item 4)."""
    text = rigid_text().replace('body2 = "slider"\naxis = [1.0, 0.0, 0.0]',
                                'body2 = "slider"\naxis = [1.0, 0.0, 0.0]\ninitial = { position = 10.0 }', 1)
    model = write(tmp_path, text)
    assert main(["run", str(model), "--no-plot"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = [ln for ln in err.splitlines() if ln.startswith("flexsim: error: ")]
    assert str(model) in line and "at t = 0 s: joint 'slide'" in line
    assert "initial position 10 m (displacement), they give 3 m" in line


def test_consistent_initial_value_gives_no_warning(tmp_path, caplog):
    text = rigid_text().replace('body2 = "slider"\naxis = [1.0, 0.0, 0.0]',
                                'body2 = "slider"\naxis = [1.0, 0.0, 0.0]\ninitial = { position = 3.0 }', 1)
    with caplog.at_level(logging.WARNING, logger="flexsim"):
        result = flexsim.load(write(tmp_path, text)).run(tmp_path / "r.h5", plot=False)
    assert result.ok
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


# ------------------------------------------------------------------ output locations
def test_results_into_a_missing_directory(tmp_path, capsys):
    """Used to name the temporary '.part' file and quote h5py's errno text."""
    model = write(tmp_path, rigid_text())
    out = tmp_path / "nodir" / "r.h5"
    assert main(["run", str(model), "--no-plot", "-o", str(out)]) == 1
    line = one_error_line(capsys)
    assert f"{out}: cannot write the results file (.h5): the directory {str(out.parent)!r} does not exist" in line
    assert ".part" not in line and not out.parent.exists()


def test_results_onto_a_directory(tmp_path, capsys):
    """Used to run the whole simulation, then fail renaming and leave '<dir>.part' beside it."""
    model = write(tmp_path, rigid_text())
    target = tmp_path / "out"
    target.mkdir()
    assert main(["run", str(model), "--no-plot", "-o", str(target)]) == 1
    line = one_error_line(capsys)
    assert f"{target}: is a directory; expected the name of a results file (.h5) to write" in line
    assert not leftovers(tmp_path) and not list(target.iterdir())


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("res")
    out = d / "r.h5"
    assert flexsim.load(write(d, rigid_text(0.02))).run(out, plot=False).ok
    return out


def test_plot_into_a_missing_directory_or_onto_a_directory(results, tmp_path, capsys):
    out = tmp_path / "nodir" / "p.png"
    assert main(["plot", str(results), "-o", str(out)]) == 1
    assert f"{out}: cannot write the plot (.png): the directory {str(out.parent)!r} does not exist" in one_error_line(capsys)
    assert main(["plot", str(results), "-o", str(tmp_path)]) == 1
    assert f"{tmp_path}: is a directory; expected the name of a plot (.png) to write" in one_error_line(capsys)
    assert not leftovers(tmp_path) and not leftovers(tmp_path.parent)


# ------------------------------------------------------------------ a run that fails
def test_lock_up_fails_with_time_and_keeps_results(tmp_path, capsys, caplog):
    """The slider driven past full extension (3 m, reached at t = 0.5 s) locks the mechanism."""
    text = rigid_text(1.0).split("[forces.fric]")[0] + '[outputs]\nsignals = ["joints.slide.position"]\n'
    text = text.replace('drive = { type = "constant_speed", speed = 1.2566370614359172 }', "")
    text = text.replace('body2 = "slider"\naxis = [1.0, 0.0, 0.0]', 'body2 = "slider"\naxis = [1.0, 0.0, 0.0]\n'
                        'drive = { type = "ramp", slope = 1.0, offset = 2.5 }', 1)
    # guesses near the folded start (slider at 2.5 m: crank pin at (0.8, 0.6))
    text = text.replace('position = [3.0, 0.0, 0.0]\nshape', 'position = [2.5, 0.0, 0.0]\nshape', 1)
    text = text.replace('position = [1.0, 0.0, 0.0]\nframes', 'position = [0.8, 0.6, 0.0]\nframes', 1)
    out = tmp_path / "r.h5"
    with caplog.at_level(logging.WARNING):
        assert main(["run", str(write(tmp_path, text)), "--no-plot", "-o", str(out)]) == 1
    assert not [r for r in caplog.records if r.getMessage().startswith("run failed")]
    model = tmp_path / "model.toml"
    line = one_error_line(capsys)  # the simulator's "run failed" warning no longer repeats it
    assert line.startswith(f"flexsim: error: {model}: the run failed: at t = 0.5 s: ") and "lock up" in line
    assert line.endswith(f"(results up to t = 0.5 s kept in {out})")
    res = flexsim.read_results(out)
    assert res.stats.status == "failed" and res.time[0] == 0.0
    assert res.time[-1] == pytest.approx(0.5, abs=0.011)  # the last 10 ms output sample before 0.5 s
    assert not leftovers(tmp_path)


# ------------------------------------------------------------------ animate, beam-sid
@pytest.mark.parametrize("argv, expected", [
    (["--panels", "0"], "--panels: expected at least 1 panel, got 0"),
    (["--poisson", "0.7"], "--poisson: expected a Poisson ratio in (-1, 0.5)"),
    (["--fps", "nan"], "--fps: expected a positive number of frames per second, got nan"),
    (["--epsilon-factor", "0"], "--epsilon-factor: expected a positive finite factor, got 0.0"),
    (["--scale", "inf"], "--scale: expected a positive finite deformation scale, got inf"),
])
def test_animate_bad_options(results, tmp_path, capsys, argv, expected):
    out = tmp_path / "a.glb"
    assert main(["animate", str(results), "-o", str(out), *argv]) == 1
    assert expected in one_error_line(capsys)
    assert not out.exists() and not list(tmp_path.iterdir())


def test_beam_sid_of_a_missing_model(tmp_path, capsys):
    model = tmp_path / "nope.toml"
    assert main(["beam-sid", str(model), "crank"]) == 1
    assert f"{model}: cannot read the model file (No such file or directory)" in one_error_line(capsys)


# ------------------------------------------------------------------ study
@pytest.mark.parametrize("study, argv, expected", [
    ("band", ["--safety", "0.5"], "--safety: expected a safety factor >= 1, got 0.5"),
    ("modes", ["--tol", "0", "--signals", "joints.slide.position"], "--tol: expected a positive finite number"),
    ("modes", ["--tol", "0.1", "--patience", "0", "--signals", "joints.slide.position"],
     "--patience: expected at least 1, got 0"),
    ("modes", ["--tol", "0.1", "--signals", "joints.slid.position"],
     "--signals: bad signal 'joints.slid.position' of "),
    ("precision", ["--integrators", "euler"], "--integrators 'euler': unknown integrator 'euler'; available: "),
    ("precision", ["--integrators", "gen-alpha:foo=1"], "--integrators 'gen-alpha:foo=1': integrator 'gen-alpha' "
                                                        "has no option 'foo'"),
    ("precision", ["--integrators", "gen-alpha:rho_inf=5"], "option 'rho_inf': expected a spectral radius"),
    ("precision", ["--reference", "euler"], "--reference 'euler': unknown integrator"),
    ("precision", ["--tolerances", "1e-4", "-1"], "--tolerances: expected a positive finite number, got -1.0"),
    ("precision", ["--steps", "0"], "--steps: expected a positive finite number, got 0.0"),
    ("precision", ["--budget", "0"], "--budget: expected a positive finite number, got 0.0"),
    ("precision", ["--reference-tolerance", "0"], "--reference-tolerance: expected a positive finite number"),
    ("stability", ["--drift-tolerance", "-1"], "--drift-tolerance: expected a positive finite number"),
    ("stability", ["--wrong-threshold", "0"], "--wrong-threshold: expected a positive finite number"),
    ("precision", ["--t-end", "-1"], "--t-end: expected a positive finite number, got -1.0"),
])
def test_study_bad_options_fail_before_any_run(tmp_path, capsys, study, argv, expected):
    """Used to run the reference first (seconds to minutes), then fail on the reference's
    error, or (band) raise a ValueError traceback; some values were accepted silently."""
    model = write(tmp_path, rigid_text())
    extra = [] if study == "band" else ["-o", str(tmp_path / "study")]
    assert main(["study", study, str(model), *argv, *extra]) == 1
    assert expected in one_error_line(capsys)
    assert not (tmp_path / "study").exists()


def test_study_output_onto_a_file(tmp_path, capsys):
    model = write(tmp_path, rigid_text())
    assert main(["study", "precision", str(model), "-o", str(model)]) == 1
    assert (f"{model}: refusing to write the study output directory over the model file ({model})"
            in one_error_line(capsys))
    other = tmp_path / "notes.txt"
    other.write_text("keep me")
    assert main(["study", "precision", str(model), "-o", str(other)]) == 1
    assert (f"{other}: exists and is a file; expected the name of a directory for the study output "
            "directory (refusing to replace the file)") in one_error_line(capsys)
    assert other.read_text() == "keep me"


def test_plot_of_an_hdf5_file_that_is_not_results(tmp_path, capsys):
    """Used to say "format_version '' on '/', expected 1.0" for any other HDF5 file (e.g. a SID)."""
    import h5py

    other = tmp_path / "rod.sid.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1.0, 2.0]
    assert main(["plot", str(other)]) == 1
    assert f"{other}: not a flexsim results file" in one_error_line(capsys)
    assert main(["animate", str(other)]) == 1
    assert f"{other}: not a flexsim results file" in one_error_line(capsys)


def test_cpu_budget_fails_with_time_and_keeps_results(tmp_path, capsys):
    model = write(tmp_path, rigid_text(1.0))
    out = tmp_path / "r.h5"
    assert main(["run", str(model), "--no-plot", "-o", str(out), "--max-cpu-time", "0.02"]) == 1
    line = one_error_line(capsys)
    assert f"{model}: the run failed: at t = " in line and "CPU time budget of 0.02 s exceeded" in line
    res = flexsim.read_results(out)
    assert res.stats.status == "failed" and 0.0 <= res.time[-1] < 1.0
    assert f"results up to t = {res.stats.t_reached:.6g} s kept" in line

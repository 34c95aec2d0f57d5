"""``flexsim study ...`` from the command line (real runs on small models)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import study_models as sm

from cli.flexsim import main


def test_precision_cli(tmp_path, capsys):
    model = sm.pendulum(tmp_path, t_end=0.5, output_step=0.05)
    out = tmp_path / "out"
    code = main(["study", "precision", str(model), "--integrators", "gen-alpha", "rk45-index1", "--tolerances",
                 "1e-3", "1e-5", "--reference", "rk45-index1", "--budget", "10", "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "work-precision of pendulum: 4 runs" in text and "rk45-index1" in text
    data = json.loads((out / "precision-pendulum.json").read_text())
    assert len(data["points"]) == 4 and all(p["status"] == "ok" for p in data["points"])
    assert (out / "precision-pendulum.png").is_file() and list((out / "cache").glob("ref-*.npz"))


def test_stability_cli_with_signals_and_options(tmp_path, capsys):
    model = sm.slider_crank(tmp_path, t_end=0.5, output_step=0.1)
    out = tmp_path / "out"
    code = main(["study", "stability", str(model), "--integrators", "rk45-index1:stabilization=none",
                 "rk45-index1", "--tolerances", "1e-3", "--signals", "joints.slide.position",
                 "--drift-tolerance", "1e-9", "--budget", "5", "-o", str(out), "--no-cache"])
    text = capsys.readouterr().out
    assert code == 0 and "failures: drift" in text
    md = (out / "stability-crank.md").read_text()
    assert "| crank | rk45-index1:stabilization=none | 1e-03 | drift |" in md
    assert "| crank | rk45-index1 | 1e-03 | ok |" in md


def test_modes_cli_and_band(tmp_path, capsys):
    model = sm.spin_up_beam(tmp_path, t_end=4.0)
    out = tmp_path / "out"
    code = main(["study", "modes", str(model), "--signals", "bodies.beam.node.b.displacement.y", "--tol", "0.05",
                 "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "smallest model meeting tol 0.05: beam: [bending_xy:1" in text
    assert (out / "modes-spin2.png").is_file()
    (tmp_path / "full").mkdir()
    assert main(["study", "band", str(sm.spin_up_beam(tmp_path / "full", t_end=8.0))]) == 0
    text = capsys.readouterr().out
    # smooth start to 10 rad/s (reached at 6 s): 1.59 Hz, times the safety factor 3
    assert "band up to 4.775 Hz" in text and "beam: keep bending_xy:1 (0.604 Hz), bending_xy:2 (3.79 Hz)" in text


def test_cli_errors(tmp_path, capsys):
    model = sm.pendulum(tmp_path)
    # without --signals and --tol: the model's signals at the default tol; a rigid model has no modes
    assert main(["study", "modes", str(model), "-o", str(tmp_path / "o")]) == 1
    assert "no flexible body with modes" in capsys.readouterr().err
    assert main(["study", "modes", str(model), "--signals", "joints.pin.position", "--tol", "0.01",
                 "-o", str(tmp_path / "o")]) == 1
    assert "no flexible body with modes" in capsys.readouterr().err
    assert main(["study", "precision", str(model), "--integrators", "nope", "-o", str(tmp_path / "o")]) == 1
    assert "unknown integrator 'nope'" in capsys.readouterr().err
    assert main(["study", "precision", str(tmp_path / "missing.toml")]) == 1
    assert "missing.toml" in capsys.readouterr().err


EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


@pytest.mark.parametrize("scene, signal", [("slider_crank", "joints.slide.position"),
                                           ("helicopter_rotor", "joints.flap.position"),
                                           ("beam_buckling", "joints.guide.position"),
                                           ("engine", "joints.cylinder.position")])
def test_precision_cli_runs_on_the_shipped_scenes(scene, signal, tmp_path, capsys):
    """Smoke test on 20 ms of each scene (the full-size studies are benchmarks/studies.py).

    A joint signal is scored (through a model variant, so SID paths must resolve): the engine
    rod's modal amplitudes do not converge in max-norm over so short a start.
    """
    model = EXAMPLES / scene / "model.toml"
    if not model.is_file():
        pytest.skip(f"{scene} is not shipped")
    code = main(["study", "precision", str(model), "--integrators", "gen-alpha-fixed", "--steps", "1e-3",
                 "--t-end", "0.02", "--output-step", "0.005", "--reference", "gen-alpha", "--reference-tolerance",
                 "1e-6", "--max-reference-error", "0.5", "--budget", "20", "--signals", signal, "-o", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    data = json.loads((tmp_path / f"precision-{scene}.json").read_text())
    assert data["points"][0]["status"] == "ok" and data["model"] == scene


SCENES = [("slider_crank", "joints.slide.position"), ("helicopter_rotor", "joints.flap.position"),
          ("beam_buckling", "joints.guide.position"), ("engine", "joints.cylinder.position")]


@pytest.mark.parametrize("scene, signal", SCENES)
def test_stability_and_modes_cli_run_on_the_shipped_scenes(scene, signal, tmp_path, capsys):
    """Smoke test of the other two studies on 20 ms of each scene: they finish, classify every
    run and write their chart (full-size maps: benchmarks/studies.py, kept in docs/)."""
    model = EXAMPLES / scene / "model.toml"
    if not model.is_file():
        pytest.skip(f"{scene} is not shipped")
    common = ["--t-end", "0.02", "--output-step", "0.005", "--signals", signal]
    code = main(["study", "stability", str(model), "--integrators", "gen-alpha", "--tolerances", "1e-3", "1e-5",
                 "--reference", "gen-alpha", "--reference-tolerance", "1e-7", "--max-reference-error", "0.5",
                 "--budget", "20", *common, "-o", str(tmp_path / "s")])
    assert code == 0, capsys.readouterr().err
    pngs = list((tmp_path / "s").glob("*.png"))
    assert pngs, "no stability chart written"
    code = main(["study", "modes", str(model), "--tol", "0.5", *common, "-o", str(tmp_path / "m")])
    assert code == 0, capsys.readouterr().err
    assert list((tmp_path / "m").glob("*.png")), "no model-order chart written"


def test_modes_cli_default_tol_and_signals(tmp_path, capsys):
    """``flexsim study modes MODEL`` alone: tol 1 % of each signal's range, the model's signals
    without its modal coordinates (which change meaning with the mode set)."""
    model = sm.spin_up_beam(tmp_path, t_end=4.0)
    code = main(["study", "modes", str(model), "-o", str(tmp_path / "out")])
    text = capsys.readouterr().out
    assert code == 0 and "smallest model meeting tol 0.01:" in text
    data = json.loads((tmp_path / "out" / "modes-spin2.json").read_text())
    assert data["tol"] == 0.01 and data["signals"] == ["bodies.beam.node.b.displacement.y"]
    assert "runs: " in text and "0 reused" in text


def test_study_cli_on_two_workers_then_resume(tmp_path, capsys, caplog):
    """--workers 2 gives the serial table (errors bit for bit, CPU times aside) and logs the
    dashboard; --resume then reuses every run."""
    pytest.importorskip("distributed")
    import csv

    model = sm.pendulum(tmp_path)
    args = ["study", "precision", str(model), "--integrators", "gen-alpha", "--tolerances", "1e-3", "1e-5",
            "--reference-tolerance", "1e-8"]
    assert main([*args, "-o", str(tmp_path / "one")]) == 0
    capsys.readouterr()
    assert main([*args, "-o", str(tmp_path / "two"), "--workers", "2"]) == 0
    assert "runs: 2 ran (0 failed), 0 reused" in capsys.readouterr().out
    assert "tasks run on a LocalCluster of 2 workers; Dask dashboard: " in caplog.text

    def table(d):
        with open(tmp_path / d / "precision-pendulum.csv", newline="") as fh:
            return [{k: v for k, v in r.items() if k != "cpu_time"} for r in csv.DictReader(fh)]

    assert table("two") == table("one")
    assert main([*args, "-o", str(tmp_path / "two"), "--resume"]) == 0
    assert "runs: 0 ran (0 failed), 2 reused" in capsys.readouterr().out

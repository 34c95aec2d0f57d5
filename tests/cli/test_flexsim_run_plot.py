"""``flexsim run`` and ``flexsim plot`` through ``cli.flexsim.main`` (stand-in simulator and real one)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import flexsim
from cli.flexsim import main

_HELPERS = Path(__file__).resolve().parents[1] / "flexsim" / "run_helpers.py"
_spec = importlib.util.spec_from_file_location("flexsim_run_helpers", _HELPERS)
helpers = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = helpers  # dataclasses look their module up there
_spec.loader.exec_module(helpers)


@pytest.fixture
def fake(monkeypatch):
    return helpers.FakeMechanics().install(monkeypatch)


def test_run_prints_summary(fake, tmp_path, capsys):
    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    out = tmp_path / "out.h5"
    assert main(["run", str(model), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    for label in ("status", "integrator", "time reached", "steps", "Newton iterations", "Jacobians",
                  "constraint drift", "CPU time", "results", "plot"):
        assert label in text, label
    assert "status             ok" in text and str(out) in text and "Newton iterations  100" in text
    assert out.is_file() and out.with_suffix(".png").is_file()


def test_run_options_reach_the_run(fake, tmp_path, capsys):
    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    assert main(["run", str(model), "--t-end", "0.02", "--no-plot", "--tolerance", "1e-4",
                 "--step", "2e-3", "--max-cpu-time", "30"]) == 0
    assert fake.settings.t_end == 0.02
    assert (fake.settings.tolerance, fake.settings.step, fake.settings.max_cpu_time) == (1e-4, 2e-3, 30.0)
    out = tmp_path / "pendulum.results.h5"
    assert out.is_file() and not out.with_suffix(".png").exists()
    assert "of 0.02 s" in capsys.readouterr().out


def test_run_failure_exits_nonzero_with_reason(fake, tmp_path, capsys):
    fake.fail_at = 0.04
    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    assert main(["run", str(model), "--no-plot"]) == 1
    captured = capsys.readouterr()
    assert "status             failed: at t = 0.04 s: Newton iteration diverged" in captured.out
    assert "the run failed: at t = 0.04 s: Newton iteration diverged" in captured.err
    assert "results up to t = 0.04 s kept" in captured.err
    assert flexsim.read_results(tmp_path / "pendulum.results.h5").stats.status == "failed"


def test_progress_bar_only_on_a_terminal(fake, tmp_path, monkeypatch, capsys):
    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    assert main(["run", str(model), "--no-plot"]) == 0
    assert fake.progress_calls == 0  # not a terminal: no progress callback at all
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main(["run", str(model), "--no-plot"]) == 0
    assert fake.progress_calls == 51


def test_run_bad_model_is_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[simulation]\nt_end = 1\n[bodies.a]\ntype = 'rigid'\nmas = 1\ninertia = [1, 1, 1]\n")
    assert main(["run", str(path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("flexsim: error: ") and "[bodies.a.mas]" in err and "did you mean 'mass'" in err


def test_run_bad_integrator_option(fake, tmp_path, capsys):
    pytest.importorskip("flexsim.solvers")
    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    assert main(["run", str(model), "--integrator", "gen-alfa"]) == 1
    assert "unknown integrator 'gen-alfa'" in capsys.readouterr().err


def test_plot_default_and_selected(fake, tmp_path, capsys):
    model = helpers.pendulum_model(tmp_path, t_end=0.1, plot=False)
    assert main(["run", str(model)]) == 0
    results = tmp_path / "pendulum.results.h5"
    assert not results.with_suffix(".png").exists()
    capsys.readouterr()
    assert main(["plot", str(results)]) == 0
    assert f"wrote {results.with_suffix('.png')}" in capsys.readouterr().out
    png = tmp_path / "sel.png"
    assert main(["plot", str(results), "-o", str(png), "--signals", "joints.pin.position",
                 "bodies/bob/position"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_plot_errors(fake, tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.h5")]) == 1
    assert "none.h5: no such results file" in capsys.readouterr().err
    model = helpers.pendulum_model(tmp_path, t_end=0.1, plot=False)
    main(["run", str(model)])
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "pendulum.results.h5"), "--signals", "joints.pin.angle"]) == 1
    assert "no signal 'joints.pin.angle'" in capsys.readouterr().err


def test_run_end_to_end_pendulum(tmp_path, capsys):
    if importlib.util.find_spec("flexsim.build") is None:  # skipped only while the module is absent
        pytest.skip("integration test: needs the mechanics (flexsim.build)")
    model = helpers.pendulum_model(tmp_path, t_end=0.3)
    assert main(["run", str(model)]) == 0
    assert "status             ok" in capsys.readouterr().out
    res = flexsim.read_results(tmp_path / "pendulum.results.h5")
    assert (tmp_path / "pendulum.results.png").is_file()
    # small-angle solution theta0 cos(2 pi t / T): the amplitude-dependent period (1.6e-4 relative)
    # shifts the phase by < 2e-4 rad in 0.3 s, i.e. < 1e-5 rad of angle; tolerance 3e-5 rad.
    t = res.time
    expected = helpers.PEND_THETA0 * np.cos(2 * np.pi * t / helpers.pendulum_period())
    np.testing.assert_allclose(res.signal("joints.pin.position"), expected, atol=3e-5)


def test_the_plot_worker_draws_the_png_the_process_itself_would(fake, tmp_path, capsys):
    import subprocess

    from cli.plot_worker import PlotWorker
    from flexsim.plot import plot_signals

    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    out = tmp_path / "out.h5"
    assert main(["run", str(model), "-o", str(out)]) == 0  # flexsim run plots through the worker
    png = out.with_suffix(".png")
    by_worker = png.read_bytes()
    assert plot_signals(out, tmp_path / "here.png") == tmp_path / "here.png"
    assert by_worker == (tmp_path / "here.png").read_bytes()  # same function, same bytes
    # a worker that dies: the caller draws the PNG itself
    dead = PlotWorker(subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(2)"],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True))
    png.unlink()
    assert dead.plot(out) == png and png.read_bytes() == by_worker


def test_the_plot_worker_reports_errors_and_ends_without_a_request(tmp_path):
    from cli.plot_worker import PlotWorker
    from flexsim.errors import FlexsimError

    worker = PlotWorker.start()
    with pytest.raises(FlexsimError, match="missing.h5"):
        worker.plot(tmp_path / "missing.h5")  # the worker's message, raised in the caller
    idle = PlotWorker.start()
    idle.close()  # the run failed early: no request, the worker is ended (not waited for)
    assert idle.proc.returncode is not None
    assert not list(tmp_path.glob("*.png"))
    # end of input without a request: the worker exits by itself without drawing
    quiet = PlotWorker.start()
    assert quiet.proc.communicate("", timeout=600)[0] == "" and quiet.proc.returncode == 0


def test_the_plot_worker_draws_into_the_figure_it_made_beforehand(fake, tmp_path, monkeypatch,
                                                                    capsys):
    """The worker's side in this process: with ``--axes N`` it makes the figure before the
    request and plot_signals draws into it (one figure made in all); a wrong count costs a
    second figure, not a different PNG; malformed arguments are refused by name."""
    import io
    import json
    import signal

    import flexsim.plot
    from cli import plot_worker
    from flexsim.results import read_results

    model = helpers.pendulum_model(tmp_path, t_end=0.1)
    out = tmp_path / "out.h5"
    assert main(["run", str(model), "-o", str(out), "--no-plot"]) == 0
    n = len(read_results(out).signals)
    made = []
    real = flexsim.plot.new_figure
    monkeypatch.setattr(flexsim.plot, "new_figure", lambda k: made.append(k) or real(k))
    monkeypatch.setattr(signal, "signal", lambda *a: None)  # the worker ignores Ctrl-C; not here
    pngs = {}
    for axes in (n, n + 1):
        made.clear()
        monkeypatch.setattr(sys, "stdin", io.StringIO(json.dumps({"results": str(out)}) + "\n"))
        capsys.readouterr()
        assert plot_worker.main(["--axes", str(axes)]) == 0
        answer = json.loads(capsys.readouterr().out.strip())
        pngs[axes] = Path(answer["ok"]).read_bytes()
        assert made == ([n] if axes == n else [n + 1, n])
    assert pngs[n] == pngs[n + 1]
    with pytest.raises(SystemExit, match=r"expected no arguments or --axes N, got \['--axes', 'x'\]"):
        plot_worker.main(["--axes", "x"])

"""``flexsim report``: the page's content checked against what the results and the SID hold.

The results are synthetic (report_helpers: a known motion written with the results writer), so each
number in the page has an independent reference: the motion that was written, the SID's own
arrays, the Euler-Bernoulli beam's analytic frequencies. The page in a real browser:
``test_report_browser.py``.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from report_helpers import BODIES, N_SAMPLES, motion
from report_helpers import decode, figures, scene_data, typed

from cli.flexsim import main
from flexsim.errors import FlexsimError, ResultsError
from flexsim.report import default_report_path, write_report
from flexsim.report.run import decimation_indices
from flexsim.report.scene3d import frame_stride


def test_page_is_self_contained(results):
    rep = write_report(results)
    assert rep.output == default_report_path(results) == results.with_name("model.html")
    html = rep.output.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>")
    # nothing is loaded from elsewhere: no external script, style sheet or image
    assert not re.search(r"<(script|img|link|iframe)[^>]+(src|href)\s*=", html, re.I)
    assert "plotly" in html.lower() and len(html) > 3_000_000  # plotly.js (about 4.8 MB) is inlined
    assert rep.n_frames == N_SAMPLES and rep.status == "ok"
    assert not list(results.parent.glob("*.tmp")) and not list(results.parent.glob("*.html.*"))


def test_scene_arrays_are_the_recorded_motion(results):
    """Per frame the page holds the written pose and modal coordinates (float32: 1e-6 relative)."""
    rep = write_report(results, scale=7.0)
    data = scene_data(rep.output)
    assert data["scale"] == 7.0 and data["up"] == "y"
    t = decode(data["time"])
    np.testing.assert_allclose(t, np.linspace(0.0, 0.2, N_SAMPLES), atol=1e-7)
    by_name = {b["name"]: b for b in data["bodies"]}
    assert set(by_name) == set(BODIES)
    assert by_name["crank"]["source"] == "rigid" and by_name["crank"]["nq"] == 0
    assert by_name["blade"]["source"] == "surface" and by_name["rod"]["source"] == "surface"
    for name in BODIES:
        b = by_name[name]
        pos = decode(b["position"]).reshape(-1, 3)
        rot = decode(b["rotation"]).reshape(-1, 3, 3)
        q = decode(b["q"]).reshape(len(t), -1)
        for f in (0, 7, N_SAMPLES - 1):
            want = motion(name, float(t[f]))
            np.testing.assert_allclose(pos[f], want["position"], atol=1e-7)
            np.testing.assert_allclose(rot[f], want["rotation"], atol=1e-6)
            np.testing.assert_allclose(q[f], want.get("q", np.zeros(0)), rtol=1e-6, atol=1e-12)


def test_scene_vertices_follow_the_sid_surface(results):
    """The rod's page geometry is the SID's surface mesh and mode shapes (exact, as flexsim animate)."""
    from fembs_py.sid.io import read_sid

    sid = read_sid(results.parent / "rod.sid.h5")
    rep = write_report(results)
    rod = next(b for b in scene_data(rep.output)["bodies"] if b["name"] == "rod")
    n = rod["n"]
    np.testing.assert_allclose(decode(rod["points"]).reshape(n, 3), sid.surface.points, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(decode(rod["modes"]).reshape(sid.nq, n, 3), sid.surface.modes,
                               rtol=1e-6, atol=1e-6 * np.abs(sid.surface.modes).max())
    np.testing.assert_array_equal(decode(rod["triangles"], "<u4").reshape(-1, 3), sid.surface.triangles)


def test_frames_are_recorded_samples_under_a_cap(results):
    rep = write_report(results, max_frames=5)
    t = decode(scene_data(rep.output)["time"])
    # 21 samples, at most 5 frames: every 5th sample (stride = ceil(21 / 5)), no interpolation
    np.testing.assert_allclose(t, np.linspace(0.0, 0.2, N_SAMPLES)[::5], atol=1e-7)
    assert frame_stride(21, 100, max_frames=5) == 5
    assert frame_stride(20001, 160, max_frames=5000, frame_bytes=3_000_000) == 5
    assert frame_stride(20001, 10_000, max_frames=5000, frame_bytes=3_000_000) == 67  # 300 frames fit
    with pytest.raises(FlexsimError, match="at least 2"):
        frame_stride(10, 10, max_frames=1)


def test_plots_hold_every_signal_and_dataset(results):
    import flexsim

    res = flexsim.read_results(results)
    figs = figures(write_report(results).output)
    titles = [f["layout"]["title"]["text"] for f in figs]
    # requested signals by entity, then every dataset by kind, in the file's (alphabetical) order
    assert titles == ["joints.j1", "bodies.rod", "joints.j1", "bodies.blade", "bodies.crank", "bodies.rod"]
    joint = figs[2]
    trace = next(tr for tr in joint["data"] if tr["name"] == "position")
    np.testing.assert_allclose(typed(trace["y"]), res.joint("j1").position[:, 0], rtol=1e-6)
    np.testing.assert_allclose(typed(trace["x"]), res.time)
    panels = [joint["layout"][k]["title"]["text"] for k in ("yaxis", "yaxis2", "yaxis3", "yaxis4")]
    assert panels == ["position [rad]", "velocity [rad/s]", "reaction [N]", "reaction [N m]"]
    assert [tr["name"] for tr in joint["data"]][-1] == "reaction[Mz]"
    rod = figs[5]
    names = [tr["name"] for tr in rod["data"]]
    assert "q[x]" in names and "position[x]" in names  # 3 columns named x, y, z


def test_sid_summary_and_validation_table(results):
    """The page lists the SID's mass, frequencies and its full-FE validation table."""
    from fembs_py.sid.io import read_sid

    sid = read_sid(results.parent / "rod.sid.h5")
    html = write_report(results).output.read_text(encoding="utf-8")
    assert f"{sid.mass:.6g} kg" in html
    for f in sid.eigenfrequencies():
        assert f"<td class=\"num\">{f:.6g}</td>" in html
    for f in sid.validation["frequency_full_hz"]:
        assert f"{f:.6g}" in html
    for case in sid.validation["static_case"]:
        assert str(case) in html


def test_beam_frequency_is_euler_bernoulli(results):
    """The blade's first frequency in the page: clamped-free Euler-Bernoulli beam,
    f1 = (1.8751^2 / 2 pi) sqrt(E I / (rho A L^4)). Steel E = 210 GPa, rho = 7850 kg/m^3 (the
    beam module's "steel"); bending about the 0.01 m side: I = b h^3 / 12. The beam's SID uses
    the analytic eigenforms, so the only error is the root 1.8751 (to 5 digits: 1e-4 relative)."""
    import flexsim

    beam = flexsim.load(results.parent / "model.toml").spec.bodies["blade"].sid
    mat_e, rho = 210e9, 7850.0
    b, h, length = 0.02, 0.01, 1.0
    f1 = 1.8751 ** 2 / (2 * math.pi) * math.sqrt(mat_e * b * h ** 3 / 12 / (rho * b * h * length ** 4))
    html = write_report(results).output.read_text(encoding="utf-8")
    shown = float(re.search(r"<h3>blade</h3>.*?<tr><td class=\"num\">1</td><td class=\"num\">([0-9.e+-]+)</td>",
                            html, re.S).group(1))
    assert shown == pytest.approx(beam.eigenfrequencies()[0], rel=1e-5)
    assert shown == pytest.approx(f1, rel=2e-3)  # the "steel" of the beam module may round E, rho


def test_failed_run_shows_failure_and_data_up_to_it(failed_results):
    rep = write_report(failed_results)
    assert rep.status == "failed"
    html = rep.output.read_text(encoding="utf-8")
    assert 'id="flexsim-failure"' in html and "Newton iteration diverged" in html
    t = decode(scene_data(rep.output)["time"])
    assert len(t) == 8 and t[-1] == pytest.approx(0.07, abs=1e-7)
    fig = figures(rep.output)[0]
    assert typed(fig["data"][0]["x"])[-1] == pytest.approx(0.07)
    assert fig["layout"]["shapes"][0]["x0"] == pytest.approx(0.07)  # the line where the run stopped


def test_run_failed_before_any_sample(tmp_path):
    from report_helpers import write_results

    rep = write_report(write_results(tmp_path, fail_after=0))
    html = rep.output.read_text(encoding="utf-8")
    assert rep.status == "failed" and rep.n_frames == 0 and rep.n_plots == 0
    assert 'id="flexsim-failure"' in html and "holds no samples" in html
    assert "The file holds no recorded samples to plot." in html


def test_not_a_results_file(tmp_path, capsys):
    text = tmp_path / "notes.h5"
    text.write_text("hello")
    with pytest.raises(ResultsError, match=r"notes\.h5: not a flexsim results file: it is not an HDF5 file"):
        write_report(text)
    import shutil

    from report_helpers import ENGINE_SID

    sid = tmp_path / "rod.sid.h5"
    shutil.copy(ENGINE_SID, sid)
    with pytest.raises(ResultsError, match=r"rod\.sid\.h5: not a flexsim results file: it is a SID file"):
        write_report(sid, tmp_path / "rod.html")
    assert main(["report", str(sid)]) == 1
    err = capsys.readouterr().err
    assert "rod.sid.h5: not a flexsim results file" in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.html"))
    assert main(["report", str(tmp_path / "missing.results.h5")]) == 1
    assert "missing.results.h5: no such results file" in capsys.readouterr().err


def test_output_rule(results, tmp_path, capsys):
    with pytest.raises(ResultsError, match="over the results file"):
        write_report(results, results)
    other = tmp_path / "page.html"
    other.write_text("not ours")
    with pytest.raises(ResultsError, match="page.html"):
        write_report(results, other)
    assert other.read_text() == "not ours"
    with pytest.raises(ResultsError, match=r"\.html"):
        write_report(results, tmp_path / "page.txt")
    with pytest.raises(FlexsimError, match="positive finite"):
        write_report(results, scale=0.0)
    assert main(["report", str(results), "--scale", "-1"]) == 1
    assert "--scale: expected a positive" in capsys.readouterr().err


def test_cli_writes_page(results, tmp_path, capsys):
    out = tmp_path / "sub" / "run.html"
    assert main(["report", str(results), "-o", str(out), "--scale", "20"]) == 0
    said = capsys.readouterr().out
    assert f"wrote {out}" in said and "21 animation frames" in said
    assert scene_data(out)["scale"] == 20.0
    # a second report over its own page is allowed (same kind of file)
    assert main(["report", str(results), "-o", str(out)]) == 0


def test_missing_model_file_uses_the_stored_model(results):
    """The results keep the model's text: with the model file gone the 3D view is still drawn."""
    (results.parent / "model.toml").unlink()
    rep = write_report(results)
    assert rep.n_frames == 21 and rep.n_plots == 6


def test_missing_model_gives_page_without_3d(results, capsys):
    """Neither the model file nor its stored text: the page has the signals, no 3D view."""
    import h5py

    (results.parent / "model.toml").unlink()
    with h5py.File(results, "r+") as f:
        f.attrs["model_toml"] = ""
    rep = write_report(results)
    html = rep.output.read_text(encoding="utf-8")
    assert rep.n_frames == 0 and 'id="flexsim-no-scene"' in html and "model.toml does not exist" in html
    assert rep.n_plots == 6  # the signals are still there


def test_decimation_keeps_extremes():
    t = np.linspace(0.0, 1.0, 100_001)
    y = np.sin(40 * t)
    y[12_345] = 5.0   # a one-sample spike
    y[77_777] = -4.0
    idx = decimation_indices(y, 4000)
    assert len(idx) <= 4000 and np.all(np.diff(idx) > 0)
    assert idx[0] == 0 and idx[-1] == len(y) - 1
    assert y[idx].max() == 5.0 and y[idx].min() == -4.0
    short = np.arange(10.0)
    np.testing.assert_array_equal(decimation_indices(short, 4000), np.arange(10))


def test_typed_arrays_carry_gaps_not_infinities():
    from flexsim.report.page import typed

    value = typed(np.array([1.0, np.inf, -np.inf, np.nan, 2.0]))
    got = decode(value["bdata"])
    assert value["dtype"] == "f4" and got[0] == 1.0 and got[4] == 2.0 and np.isnan(got[1:4]).all()
    with pytest.raises(FlexsimError, match="not int8"):
        typed(np.zeros(2), "int8")


def test_json_in_a_script_element_cannot_end_or_hide_the_element():
    """A name with ``</script>`` or ``<!--<script`` inside the page's JSON would end the data
    block early, or keep it open past its end (the HTML parser's escaped state): every ``<``
    is written as ``\\u003c`` and the JSON reads back the same."""
    import json

    from flexsim.report.page import json_for_script

    data = {"bodies": [{"name": "a</script><!--<script>b", "source": "x<y"}], "n": [1, 2]}
    text = json_for_script(data)
    assert "<" not in text
    assert json.loads(text) == data

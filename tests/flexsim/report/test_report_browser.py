"""The report page in a real browser: headless Chromium (Debian's ``chromium``), offline.

Checks what only a browser can tell: the page runs without a JavaScript error, draws its
plots and its 3D view (a screenshot whose 3D region holds the bodies' colours), reports the
number of animation frames it holds, and asks the network for nothing (Chromium's NetLog and
the page's Resource Timing). A control page that does make an error and requests proves that
the checks can fail.

Chromium is part of the test environment (``.ci/run`` installs it). Without it the test fails
and says so, unless ``FLEXSIM_SKIP_BROWSER=1`` is set (a local run without a browser).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from report_helpers import N_SAMPLES, motion
from report_helpers import decode, figures, scene_data, typed

import flexsim
from fembs_py.sid.io import read_sid

from flexsim.report import write_report
from flexsim.report.browser import find_chromium, load_page, load_page_real_time, screenshot
from flexsim.report.page import page, write_page

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def chromium() -> str:
    exe = find_chromium()
    if exe is None:
        if os.environ.get("FLEXSIM_SKIP_BROWSER"):
            pytest.skip("no Chromium and FLEXSIM_SKIP_BROWSER is set")
        pytest.fail("headless Chromium is needed for the report's browser test and none was found "
                    "(Debian: apt-get install chromium; .ci/run installs it; or set FLEXSIM_CHROMIUM, "
                    "or FLEXSIM_SKIP_BROWSER=1 to skip locally)")
    return exe


def chromatic_fraction(png, rect) -> float:
    """Share of the pixels in ``rect`` (x, y, w, h) that are coloured (max - min channel > 12 of
    255): the bodies' shaded palette colours. Axes, grid, tick labels and the white background are
    neutral grey, so a 3D view that draws no body scores about the legend swatches' 0.1 %."""
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    x, y, w, h = rect
    region = img[y:y + h, x:x + w]
    assert region.size, f"the 3D view's rectangle {rect} lies outside the {img.shape[1]}x{img.shape[0]} screenshot"
    return float(((region.max(axis=2) - region.min(axis=2)) > 12).mean())


def test_report_in_headless_chromium(results, tmp_path, chromium):
    rep = write_report(results, tmp_path / "run.html", scale=10.0)
    # as opened: the requested signals' 2 figures drawn, the 4 of the folded groups not yet
    opened = load_page(rep.output, exe=chromium).attributes
    assert opened.get("ready") == "1" and opened["errors"] == "0", opened
    assert opened["plots"] == "2" and opened["figures"] == "6" and opened["frames"] == str(N_SAMPLES)
    load = load_page(rep.output, exe=chromium, fragment="open-all")  # every group opened: all drawn
    a = load.attributes
    assert a.get("ready") == "1", f"the page did not finish drawing: {a}"
    assert load.errors == () and a["errors"] == "0", load.errors
    assert not [c for c in load.console if "Uncaught" in c or "Error" in c], load.console
    assert a["plots"] == a["figures"] == str(rep.n_plots) == "6"
    assert a["frames"] == str(N_SAMPLES)
    assert load.requests == () and a["resources"] == "0", load.requests

    # the page's own kinematics, x = r + R (c + K sum_k modes_k q_k), at the last frame against the
    # written motion and the SID's surface evaluated here in float64 (the page computes in float32
    # from float32 data: 1e-5 of the 1.2 m scene is far above its rounding, far below a pixel)
    shown = [np.array(v.split(","), dtype=float) for v in a["last-vertices"].split(";")]
    geometry = {"crank": None, "blade": flexsim.load(results.parent / "model.toml").spec.bodies["blade"].sid.surface,
                "rod": read_sid(results.parent / "rod.sid.h5").surface}
    data = scene_data(rep.output)
    for b, x in zip(data["bodies"], shown):
        want = motion(b["name"], 0.2)
        c = decode(b["points"]).reshape(-1, 3)[b["n"] // 2]  # the rigid box's vertex: from the page
        surf = geometry[b["name"]]
        if surf is not None:
            c = surf.points[b["n"] // 2] + 10.0 * np.einsum("k,kj->j", want["q"], surf.modes[:, b["n"] // 2])
        np.testing.assert_allclose(x, want["position"] + want["rotation"] @ c, atol=1e-5)

    png = screenshot(rep.output, tmp_path / "run.png", exe=chromium)
    rect = tuple(int(v) for v in a["scene-rect"].split(","))
    # the bodies cover about 1 % of the 3D view at the initial camera; the legend's three colour
    # swatches (about 16 x 12 px each) are 0.1 % of its 1216 x 562 px: 0.4 % means bodies drawn
    assert chromatic_fraction(png, rect) > 0.004


def test_report_opened_in_real_time_reports_its_own_clock(results, tmp_path, chromium):
    # benchmarks/report.py times a user's opening of the page without virtual time: the
    # DevTools protocol over a pipe, polling the probe until ready. The page's clock (from
    # navigation start) and the time measured outside the browser must agree in order: the
    # first screen before everything drawn, both within the time waited.
    rep = write_report(results, tmp_path / "run.html", scale=10.0)
    load = load_page_real_time(rep.output, exe=chromium, fragment="open-all")
    a = load.attributes
    assert a["ready"] == "1" and a["errors"] == "0" and a["plots"] == "6", a
    assert a["frames"] == str(N_SAMPLES)
    first, drawn = float(a["first-ms"]) / 1e3, float(a["load-ms"]) / 1e3
    # the page's clock starts at navigation, ours at the navigation command (before it) and
    # stops at a poll every 20 ms after ready
    assert 0.0 < first <= drawn <= load.ready_s + 1e-3
    assert load.start_s > 0.0


def test_decimated_plots_show_each_line_min_and_max(results, tmp_path, chromium):
    """Lines decimated to 3 pixel columns (8 of the 21 samples at most) still reach, as the
    browser plotted them, the smallest and largest value of the whole line: those of the
    undecimated page's arrays (float32 of the written results, compared exactly)."""
    full = figures(write_report(results, tmp_path / "full.html").output)
    rep = write_report(results, tmp_path / "few.html", plot_columns=3)
    few = figures(rep.output)
    assert max(len(typed(tr["y"])) for f in few for tr in f["data"]) <= 8 < N_SAMPLES  # decimated
    a = load_page(rep.output, exe=chromium, fragment="open-all").attributes
    assert a.get("ready") == "1" and a["errors"] == "0" and a["plots"] == str(len(full)), a
    drawn = dict(item.split(":", 1) for item in a["plot-ranges"].split(";"))
    for k, fig in enumerate(full):
        lines = drawn[f"plot-{k}"].split("|")
        assert len(lines) == len(fig["data"])
        for trace, line in zip(fig["data"], lines):
            y = typed(trace["y"])
            lo, hi = (float(v) for v in line.split(","))
            assert (lo, hi) == (float(y.min()), float(y.max())), (trace["name"], lo, hi)


def test_probe_sees_errors_and_requests(tmp_path, chromium):
    """Control: a page that throws, logs an error and fetches is caught by every check."""
    script = """
    window.flexsimProbe.extra.control = 1;
    fetch('http://report-test.invalid/data.json').catch(function () {});
    console.error('control error');
    setTimeout(function () { null.boom(); }, 0);
    """
    body = '<img src="https://report-test.invalid/a.png" alt=""><div id="flexsim-scene"></div>'
    out = write_page(tmp_path / "control.html", page("control", body, [script]))
    load = load_page(out, exe=chromium)
    assert load.attributes.get("control") == "1"
    assert any("control error" in e for e in load.errors)
    assert any("report-test.invalid/data.json" in u for u in load.requests)
    assert any("report-test.invalid/a.png" in u for u in load.requests)


def test_study_page_in_headless_chromium(tmp_path, chromium):
    """A study page (flexsim study --html) draws its charts offline without an error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexsim.studies.output import collecting_charts, save_figure, write_study_html

    with collecting_charts() as charts:
        fig, ax = plt.subplots()
        ax.loglog([1e-3, 1e-2, 1e-1], [1e-6, 1e-4, 1e-2], "o-", label="gen-alpha")
        ax.axhline(1e-7, ls="--", label="reference")
        ax.legend()
        save_figure(fig, tmp_path / "precision-x.png")
        plt.close(fig)
    page = write_study_html(tmp_path / "precision-x.html", "study", charts)
    load = load_page(page, exe=chromium)
    assert load.attributes.get("ready") == "1" and load.errors == ()
    assert load.attributes["plots"] == "1" and load.requests == ()


def _box(lo, hi):
    """The 8 corners and 12 triangles of an axis-aligned box."""
    corners = np.array([[(hi if m >> a & 1 else lo)[a] for a in range(3)] for m in range(8)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return corners, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])


def _still_body(name, color, points, triangles):
    from flexsim.report.page import b64_array

    frames = 2
    return {"name": name, "source": "rigid", "color": color, "n": len(points), "nq": 0,
            "points": b64_array(points), "triangles": b64_array(triangles, "uint32"),
            "modes": b64_array(np.zeros((0, len(points), 3))), "position": b64_array(np.zeros((frames, 3))),
            "rotation": b64_array(np.tile(np.eye(3).ravel(), (frames, 1))), "q": b64_array(np.zeros((frames, 0)))}


def test_viewer_hides_what_is_behind_by_depth_not_by_drawing_order(tmp_path, chromium):
    """The 3D view resolves visibility per pixel (a depth buffer), so a small box in front of
    a tilted plate is seen even where the plate's triangle is, on average, nearer the viewer
    than the whole box (an order of triangles by their mean depth, the painter's algorithm,
    would paint the plate over it, and so would drawing the bodies in their order).

    Camera at azimuth 0, elevation 0 with z up: screen right = +y, screen up = +z, towards
    the viewer = +x. The plate x = -2 y (|y|, |z| <= 1) is two triangles; the one holding
    (y, z) = (0.5, 0) has mean depth x = -2/3; the box (x in [-0.78, -0.72], y in [0.4, 0.6],
    |z| <= 0.1) lies nearer than the plate everywhere (there x <= -0.8) and farther than -2/3.
    """
    from flexsim.report.page import b64_array
    from flexsim.report.scene3d import ScenePayload
    from flexsim.report.viewer import VIEWER_JS, scene_section

    plate = np.array([[2.0, -1, -1], [-2, 1, -1], [-2, 1, 1], [2, -1, 1]])
    box_points, box_triangles = _box((-0.78, 0.4, -0.1), (-0.72, 0.6, 0.1))
    data = {"time": b64_array(np.array([0.0, 1.0])),
            "up": "z", "scale": 1.0, "range": [[-2.0, 2.0], [-1.0, 1.0], [-1.0, 1.0]],
            # the box first: drawn first, so the plate's triangles come after it
            "bodies": [_still_body("box", "rgb(220,40,40)", box_points, box_triangles),
                       _still_body("plate", "rgb(40,40,220)", plate, np.array([[0, 1, 2], [0, 2, 3]]))]}
    out = write_page(tmp_path / "depth.html",
                     page("depth", scene_section(ScenePayload(data, 2, 2)), [VIEWER_JS]))
    probe = """(function () {
      var S = window.flexsimScene, canvas = document.querySelector('#flexsim-scene canvas');
      var dpr = window.devicePixelRatio || 1;
      function seen(x, y, z) {
        var p = S.project(x, y, z), c = canvas.getContext('2d').getImageData(Math.floor(p[0] * dpr), Math.floor(p[1] * dpr), 1, 1).data;
        return {body: S.bodyAt(p[0], p[1]), rgb: [c[0], c[1], c[2]]};
      }
      S.setView(0, 0);
      var out = {box: seen(-0.72, 0.5, 0), plate: seen(-0.5, 0.25, 0), other: seen(1.0, -0.5, 0.5), empty: seen(0, 0, 1.03)};
      document.querySelectorAll('#flexsim-scene input[type=checkbox]')[0].click();  // the legend: hide the box
      S.setView(0, 0);
      out.hidden = seen(-0.72, 0.5, 0);
      return JSON.stringify(out);
    })()"""
    load = load_page_real_time(out, exe=chromium, evaluate=probe)
    assert load.attributes["errors"] == "0" and load.attributes["frames"] == "2", load.attributes
    seen = json.loads(load.value)
    red, blue = (lambda c: c[0] > 2 * c[2]), (lambda c: c[2] > 2 * c[0])
    assert seen["box"]["body"] == "box" and red(seen["box"]["rgb"]), seen
    assert seen["plate"]["body"] == "plate" and blue(seen["plate"]["rgb"]), seen
    assert seen["other"]["body"] == "plate" and blue(seen["other"]["rgb"]), seen  # the plate's other triangle
    assert seen["empty"]["body"] is None and seen["empty"]["rgb"] == [255, 255, 255], seen
    assert seen["hidden"]["body"] == "plate" and blue(seen["hidden"]["rgb"]), seen

"""``flexsim study ... --html``: the charts as one interactive page beside the PNG/CSV/JSON.

The page's figures are read back from the matplotlib charts; each test checks them against the
numbers the study wrote itself (its JSON/CSV), so a conversion that drops or moves a point fails.
"""

from __future__ import annotations

import base64
import csv
import json
import math
import re

import numpy as np
import pytest
from fake_runner import FakeRunner, adaptive

import study_models as sm
from cli.flexsim import main
from flexsim.studies.output import chart_figure, collecting_charts, study_html_path, write_study_html
from flexsim.studies.precision import precision_study, write_precision
from flexsim.studies.stability import stability_study, write_stability


def _typed(value: dict) -> np.ndarray:
    return np.frombuffer(base64.b64decode(value["bdata"]), dtype="<" + value["dtype"])


def _figures(page) -> list[dict]:
    html = page.read_text(encoding="utf-8")
    return [json.loads(m.replace("<\\/", "</")) for m in
            re.findall(r'<script type="application/json" class="flexsim-figure"[^>]*>(.*?)</script>', html, re.S)]


def test_chart_figure_keeps_lines_points_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fig, (ax, ax2) = plt.subplots(1, 2)
    ax.loglog([1e-3, 1e-2, 1e-1], [1e-6, 1e-4, 1e-2], "o-", label="method A")
    ax.loglog([1e-3, 1e-1], [1e-5, 1e-3], "s--", label="method B")
    ax.annotate("tol 1e-6", (1e-2, 1e-4))
    ax.set_xlabel("CPU time [s]")
    ax.set_title("work-precision")
    ax2.scatter([1e-3, 1e-2], [0, 1], c=["#2ca02c", "#d62728"])
    ax2.set_xscale("log")
    ax2.set_yticks([0, 1])
    ax2.set_yticklabels(["scene | a", "scene | b"])
    ax2.invert_yaxis()
    ax2.legend(handles=[Patch(color="#2ca02c", label="ok"), Patch(color="#d62728", label="drift")])
    fig.canvas.draw()  # as after savefig: the log axes' tick labels are mathtext then
    figs = chart_figure(fig)
    plt.close(fig)
    assert len(figs) == 2
    lines = figs[0]["data"]
    assert [t["name"] for t in lines] == ["method A", "method B"]
    np.testing.assert_array_equal(_typed(lines[0]["x"]), [1e-3, 1e-2, 1e-1])
    np.testing.assert_array_equal(_typed(lines[0]["y"]), [1e-6, 1e-4, 1e-2])
    assert lines[0]["mode"] == "lines+markers" and lines[1]["line"]["dash"] == "dash"
    lay = figs[0]["layout"]
    assert lay["xaxis"]["type"] == "log" and lay["yaxis"]["type"] == "log"
    assert "ticktext" not in lay["xaxis"] and "ticktext" not in lay["yaxis"]  # plotly's own log ticks
    assert lay["xaxis"]["title"]["text"] == "CPU time [s]" and lay["title"]["text"] == "work-precision"
    note = lay["annotations"][0]
    assert note["text"] == "tol 1e-6" and (note["x"], note["y"]) == pytest.approx((-2.0, -4.0))  # log10
    pts = figs[1]["data"]
    assert [t["name"] for t in pts] == ["ok", "drift"]
    np.testing.assert_array_equal(_typed(pts[1]["x"]), [1e-2])
    y2 = figs[1]["layout"]["yaxis"]
    assert y2["ticktext"] == ["scene | a", "scene | b"] and y2["autorange"] == "reversed"


def test_collecting_is_off_outside_the_context(tmp_path):
    smap = stability_study(None, integrators=["a", "drifts"], tolerances=[1e-2, 1e-5], runner=FakeRunner(),
                           reference="a", reference_tolerance=1e-9, adaptive=adaptive, drift_tolerance=1e-6,
                           wrong_threshold=0.01, name="fake")
    with collecting_charts() as charts:
        paths = write_stability(smap, tmp_path)
    write_stability(smap, tmp_path / "again")  # not collected
    assert [c[0] for c in charts] == [paths["png"]]
    page = write_study_html(study_html_path(charts), "stability", charts)
    assert page == tmp_path / "stability-fake.html"
    html = page.read_text(encoding="utf-8")
    assert "stability-fake.csv" in html and "<td>drift</td>" in html  # the CSV table under the chart
    fig = _figures(page)[0]
    by_verdict = {}
    for t in fig["data"]:
        by_verdict.setdefault(t["name"], []).extend(_typed(t["x"]))
    legend = [t["name"] for t in fig["data"] if t["showlegend"]]
    assert sorted(legend) == sorted(by_verdict)  # each verdict once in the legend
    with open(paths["csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    for verdict, xs in by_verdict.items():
        want = sorted(float(r["setting"]) for r in rows if r["verdict"] == verdict)
        np.testing.assert_allclose(sorted(xs), want, rtol=1e-5)  # the CSV holds 6 digits


def test_precision_points_in_the_page(tmp_path):
    study = precision_study(None, integrators=["a", "fixed"], tolerances=[1e-3, 1e-4], steps=[1e-2, 1e-3],
                            runner=FakeRunner(), reference="a", reference_tolerance=1e-9,
                            cache_dir=tmp_path / "cache", adaptive=adaptive, name="fake")
    with collecting_charts() as charts:
        paths = write_precision(study, tmp_path)
    page = write_study_html(study_html_path(charts), "precision", charts, "machine X")
    data = json.loads(paths["json"].read_text())
    fig = _figures(page)[0]
    names = [t["name"] for t in fig["data"]]
    assert names[:2] == ["a", "fixed"] and names[2].startswith("reference self error")
    floor = _typed(fig["data"][2]["y"])
    assert np.all(floor == pytest.approx(data["reference_floor"], rel=1e-12))  # the axhline, in data units
    for trace in fig["data"][:2]:
        pts = [p for p in data["points"] if p["method"] == trace["name"]]
        np.testing.assert_allclose(_typed(trace["x"]), [max(p["cpu_time"], 1e-4) for p in pts], rtol=1e-12)
        ys = _typed(trace["y"])
        assert len(ys) == len(pts) and all(math.isfinite(y) for y in ys)
    assert "machine X" in page.read_text(encoding="utf-8")


def test_study_cli_html(tmp_path, capsys):
    model = sm.pendulum(tmp_path, t_end=0.3, output_step=0.05)
    out = tmp_path / "out"
    code = main(["study", "precision", str(model), "--integrators", "rk45-index1", "--tolerances", "1e-3",
                 "--reference", "rk45-index1", "--budget", "10", "-o", str(out), "--html", "--no-cache"])
    text = capsys.readouterr().out
    page = out / "precision-pendulum.html"
    assert code == 0 and f"html: {page}" in text
    assert (out / "precision-pendulum.png").is_file() and (out / "precision-pendulum.json").is_file()
    assert len(_figures(page)) == 1
    assert main(["study", "precision", str(model), "--integrators", "rk45-index1", "--tolerances", "1e-3",
                 "--reference", "rk45-index1", "--budget", "10", "-o", str(tmp_path / "o2"), "--no-cache"]) == 0
    assert not list((tmp_path / "o2").glob("*.html"))  # no page without --html

"""Gr and Ge column layouts detected separately; mixed-layout files; flexsim warns on a failed relation.

Third-party beam ``.SID_FEM`` files write Gr mode-grouped and Ge axis-grouped; with one
option for both, ``fembs info --check`` failed under either choice. The independent
reference is the construction: the files here are written from bodies that satisfy every
relation (the FEMBS file, and a point-mass body built by the formulas of DESIGN.md
Appendix A), so reading them back must reproduce those bodies to the 12 written digits.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from cli.fembs import main
from fembs_py.sid import SIDFormatError, Taylor, check_consistency, read_sid, write_sid
from fembs_py.sid.io import read_sid_layouts
from fembs_py.sid.layout import resolve_layouts
from fembs_py.sid.sid_fem import format_sid
from sid_helpers import assert_same_sid, modal_model, shared_file, synthetic_sid

#: The ASCII form keeps 12 significant digits (relative rounding <= 5e-12 per entry).
ASCII_RTOL = 5e-12


def _bodies():
    yield "five_node_model", lambda: read_sid(shared_file("five_node_model.sid_fem"))
    yield "point-mass", lambda: synthetic_sid(4, nq=3, extras=False)


@pytest.fixture(params=[name for name, _ in _bodies()])
def body(request):
    return dict(_bodies())[request.param]()


def _mixed(tmp_path, sid, name="beam.SID_FEM"):
    """The body written as the third-party files are: Gr mode-grouped, Ge axis-grouped."""
    path = tmp_path / name
    write_sid(path, sid, gr_layout="mode", ge_layout="axis")
    return path


def test_mixed_file_is_read_right_by_detection(body, tmp_path):
    assert check_consistency(body).ok  # the reference body satisfies every relation
    path = _mixed(tmp_path, body)
    sid, (gr, ge) = read_sid_layouts(path)
    assert (gr.term, gr.layout, gr.how) == ("Gr", "mode", "detected")
    assert (ge.term, ge.layout, ge.how) == ("Ge", "axis", "detected")
    # the kept layout holds to the written digits; the other fails by O(1)
    assert gr.deviation["mode"] < 1e-10 and gr.deviation["axis"] > 1e-3
    assert ge.deviation["axis"] < 1e-10 and ge.deviation["mode"] > 1e-3
    assert_same_sid(body, sid, rtol=ASCII_RTOL)
    assert check_consistency(sid).ok
    assert "Gr: mode-grouped (detected: J/Gr holds only so" in gr.describe()


def test_one_option_for_both_fails_on_the_mixed_file(body, tmp_path):
    # The reported symptom: either value of the old single option breaks one relation.
    path = _mixed(tmp_path, body)
    axis = check_consistency(read_sid(path, gr_layout="axis"))
    mode = check_consistency(read_sid(path, gr_layout="mode"))
    assert [r.name for r in axis.failed] == ["J/Gr"]
    assert [r.name for r in mode.failed] == ["Ge/Cr"]
    given = read_sid(path, gr_layout="mode", ge_layout="axis")
    assert_same_sid(body, given, rtol=ASCII_RTOL)


def test_each_layout_combination_round_trips(tmp_path):
    sid = synthetic_sid(5, nq=4, extras=False)
    for gr in ("axis", "mode"):
        for ge in ("axis", "mode"):
            path = tmp_path / f"{gr}-{ge}.sid_fem"
            write_sid(path, sid, gr_layout=gr, ge_layout=ge)
            back, choices = read_sid_layouts(path)
            assert [c.layout for c in choices] == [gr, ge]
            assert_same_sid(sid, back, rtol=ASCII_RTOL)


def test_undecidable_cases_keep_the_fembs_layout():
    sid = synthetic_sid(6, nq=3, extras=False)
    # J without m1: J/Gr does not apply, so Gr cannot be told
    no_j1 = dataclasses.replace(sid, J=Taylor(sid.J.m0, sid.nq, name="J"))
    _, (gr, ge) = resolve_layouts(no_j1)
    assert (gr.layout, gr.how, ge.how) == ("axis", "undetectable", "detected")
    assert "J/Gr does not apply; FEMBS layout assumed" in gr.describe()
    # one mode: the two layouts are the same columns
    one = synthetic_sid(6, nq=1, extras=False)
    _, (gr, ge) = resolve_layouts(one)
    assert (gr.how, ge.how) == ("either", "either") and gr.layout == ge.layout == "axis"
    # a damaged Ge satisfies neither layout: reported, FEMBS layout kept
    rng = np.random.default_rng(0)
    bad = dataclasses.replace(sid, Ge=Taylor(rng.normal(size=sid.Ge.m0.shape), sid.nq, name="Ge"))
    _, (gr, ge) = resolve_layouts(bad)
    assert (gr.how, ge.how, ge.layout) == ("detected", "neither", "axis")
    assert "Ge/Cr fails either way" in ge.describe()


def test_bad_layout_option():
    with pytest.raises(SIDFormatError, match=r"ge_layout must be one of \('axis', 'mode', 'auto'\), "
                                             r"got 'rows'"):
        read_sid(shared_file("example.sid_fem"), ge_layout="rows")
    with pytest.raises(ValueError, match=r"ge_layout must be one of \('axis', 'mode'\), got 'auto'"):
        format_sid(synthetic_sid(0, extras=False), ge_layout="auto")


# ------------------------------------------------------------------ command line
def test_info_says_which_layout_and_check_passes(tmp_path, capsys):
    path = _mixed(tmp_path, read_sid(shared_file("five_node_model.sid_fem")))
    assert main(["info", "--check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "columns of Gr: mode-grouped (detected: J/Gr holds only so" in out
    assert "columns of Ge: axis-grouped (detected: Ge/Cr holds only so" in out
    assert "all applicable relations hold" in out
    # --gr-layout alone still sets both (as before) and so fails here ...
    for layout, failed in (("axis", "J/Gr"), ("mode", "Ge/Cr")):
        assert main(["info", "--check", "--gr-layout", layout, str(path)]) == 1
        out = capsys.readouterr().out
        assert f"FAILED: {failed}" in out and f"columns of Gr: {layout}-grouped (as given)" in out
    # ... and with --ge-layout each term has its own
    assert main(["info", "--check", "--gr-layout", "mode", "--ge-layout", "axis", str(path)]) == 0
    assert "all applicable relations hold" in capsys.readouterr().out


def test_convert_reports_detection_and_writes_each_layout(tmp_path, capsys):
    src = read_sid(shared_file("five_node_model.sid_fem"))
    path = _mixed(tmp_path, src)
    out = tmp_path / "fembs.SID_FEM"
    assert main(["convert", str(path), str(out)]) == 0
    text = capsys.readouterr().out
    assert f"read {path}: columns of Gr: mode-grouped (detected" in text
    assert out.read_text() == format_sid(src)  # FEMBS layout: axis-grouped both
    again = tmp_path / "again.SID_FEM"
    assert main(["convert", str(out), str(again), "--out-gr-layout", "mode",
                 "--out-ge-layout", "axis"]) == 0
    assert again.read_text() == path.read_text()


# ------------------------------------------------------------------ flexsim
def test_flexsim_warns_when_a_relation_fails(tmp_path, caplog):
    from flexsim.model import load_model

    sid = synthetic_sid(7, nq=3, extras=False)
    # Oe0 with the wrong sign (a convention slip): Oe/J fails under every layout
    bad = dataclasses.replace(sid, Oe=Taylor(-sid.Oe.m0, sid.nq, sid.Oe.m1, name="Oe"))
    write_sid(tmp_path / "bad.sid.h5", bad)
    with caplog.at_level(logging.WARNING, logger="flexsim.model.loader"):
        load_model(modal_model(tmp_path, "bad.sid.h5", "beam"))
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1, warnings
    assert "[bodies.beam.sid]: the SID file" in warnings[0] and "bad.sid.h5" in warnings[0]
    assert "fails the consistency relation Oe/J (Oe0 = -1/2 d(w^T J w)/dq" in warnings[0]


def test_flexsim_reads_a_mixed_file_without_warning(tmp_path, caplog):
    from flexsim.model import load_model

    sid = synthetic_sid(7, nq=3, extras=False)
    _mixed(tmp_path, sid, "mixed.SID_FEM")
    with caplog.at_level(logging.INFO):
        spec = load_model(modal_model(tmp_path, "mixed.SID_FEM", "beam"))
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert any("mixed.SID_FEM: Gr: mode-grouped (detected" in r.getMessage() for r in caplog.records)
    body = spec.bodies[0] if isinstance(spec.bodies, (list, tuple)) else spec.bodies["beam"]
    assert_same_sid(sid, body.sid, rtol=ASCII_RTOL)

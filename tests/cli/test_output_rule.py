"""The one output-path rule of every command that writes (issues 13.3, 22.1, 14.11).

An output that is one of the command's inputs, that has the wrong suffix, or that exists
and is a file (or directory) of another kind is refused with one line naming it, before
any work, and nothing on disk changes. The rule is ``fembs_py.files.check_output_path``;
these tests go through the command lines.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

from cli.fembs import main as fembs
from cli.flexsim import main as flexsim
from fembs_py.files import UnsafeOutputError, check_output_path

REPO = Path(__file__).resolve().parents[2]
RIGID = REPO / "examples" / "slider_crank" / "model_rigid.toml"
ENGINE = REPO / "examples" / "engine"


def snapshot(directory: Path) -> dict[str, str]:
    """Every file under ``directory`` with the hash of its content."""
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def error_line(capsys, tool: str = "flexsim") -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith(f"{tool}: error: ")
    return lines[0]


@pytest.fixture
def engine(tmp_path) -> Path:
    """The engine model beside the SID file of its piston rod."""
    for name in ("model.toml", "piston_rod.sid.h5"):
        shutil.copy(ENGINE / name, tmp_path / name)
    return tmp_path / "model.toml"


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """A short rigid run: its model and results file in a directory of their own."""
    d = tmp_path_factory.mktemp("rule")
    model = d / "model.toml"
    model.write_text(RIGID.read_text().replace("t_end = 10.0", "t_end = 0.03").replace("plot = true", "plot = false"))
    assert flexsim(["run", str(model)]) == 0
    return d / "model.results.h5"


def work_copy(results: Path, tmp_path: Path) -> Path:
    for p in results.parent.iterdir():
        shutil.copy(p, tmp_path / p.name)
    return tmp_path / results.name


# ------------------------------------------------------------------ flexsim run (13.3)
@pytest.mark.parametrize("target, expected", [
    ("model.toml", "model.toml: refusing to write the results file (.h5) over the model file "
                   "({d}/model.toml); choose another output name"),
    ("piston_rod.sid.h5", "piston_rod.sid.h5: refusing to write the results file (.h5) over the SID file "
                          "of body 'rod' ({d}/piston_rod.sid.h5); choose another output name"),
    ("out.png", "out.png: the results file (.h5) must have a name ending in .h5"),
    ("plainfile/a.h5", "plainfile/a.h5: cannot write the results file (.h5): 'plainfile' is a file, "
                       "not a directory"),
])
def test_run_output_that_would_destroy_an_input_is_refused(engine, capsys, monkeypatch, target, expected):
    """Used to exit 0 and overwrite the model or the SID it reads; any suffix was taken."""
    monkeypatch.chdir(engine.parent)
    (engine.parent / "plainfile").write_text("a file")
    before = snapshot(engine.parent)
    assert flexsim(["run", "model.toml", "-o", target, "--no-plot"]) == 1
    assert error_line(capsys) == "flexsim: error: " + expected.format(d=engine.parent)
    assert snapshot(engine.parent) == before  # nothing written, nothing changed


def test_run_does_not_overwrite_a_sid_file_it_does_not_read(engine, capsys):
    other = engine.parent / "other.sid.h5"
    shutil.copy(engine.parent / "piston_rod.sid.h5", other)
    before = snapshot(engine.parent)
    assert flexsim(["run", str(engine), "-o", str(other), "--no-plot"]) == 1
    assert error_line(capsys) == (f"flexsim: error: {other}: exists and is a SID file, not a results file "
                                  "(.h5); refusing to overwrite it (remove it or choose another name)")
    assert snapshot(engine.parent) == before


def test_run_checks_its_plot_before_the_run(tmp_path, capsys):
    """[outputs].plot = true and a non-PNG file at the plot's name: refused before the run,
    not after it (the results file is not written either)."""
    model = tmp_path / "m.toml"
    model.write_text(RIGID.read_text().replace("t_end = 10.0", "t_end = 0.02"))
    (tmp_path / "m.results.png").write_text("my notes")
    assert flexsim(["run", str(model)]) == 1
    assert "m.results.png: exists and is a file of another kind, not a plot (.png)" in error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.results.png", "m.toml"]


# ------------------------------------------------------------------ flexsim animate (22.1)
@pytest.mark.parametrize("fmt", ["obj", "glb", "pvd"])
def test_animate_onto_the_model_file_is_refused(results, tmp_path, capsys, fmt):
    """``--format obj -o model.toml`` used to turn the model into a directory of OBJ files."""
    res = work_copy(results, tmp_path)
    model = tmp_path / "model.toml"
    before = snapshot(tmp_path)
    assert flexsim(["animate", str(res), "--model", str(model), "--format", fmt, "-o", str(model)]) == 1
    line = error_line(capsys)
    assert f"{model}: " in line
    what = {"obj": "OBJ sequence directory", "glb": "glTF animation (.glb)", "pvd": "ParaView collection (.pvd)"}
    assert f"refusing to write the {what[fmt]} over the model file ({model})" in line
    # the results name another copy of the model: this one is still a file of another kind
    assert flexsim(["animate", str(res), "--format", "obj", "-o", str(model)]) == 1
    assert error_line(capsys) == (f"flexsim: error: {model}: exists and is a file; expected the name of a "
                                  "directory for the OBJ sequence directory (refusing to replace the file)")
    assert snapshot(tmp_path) == before


def test_animate_obj_into_the_directory_of_its_inputs_is_refused(results, tmp_path, capsys, monkeypatch):
    """The OBJ directory is replaced as a whole: ``-o .`` would have removed the model and results."""
    res = work_copy(results, tmp_path)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    assert flexsim(["animate", res.name, "--format", "obj", "-o", "."]) == 1
    assert error_line(capsys) == (f"flexsim: error: {tmp_path}: refusing to replace this directory by the "
                                  f"OBJ sequence directory: it holds the results file ({res.name}); choose "
                                  "another output directory")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("fmt, name, make, expected", [
    ("obj", "anim", lambda p: (p.mkdir(), (p / "notes.txt").write_text("x")),
     "anim: exists and holds files this command does not write (notes.txt); refusing to replace it by "
     "the OBJ sequence directory"),
    ("glb", "a.glb", lambda p: p.write_text("not glTF"),
     "a.glb: exists and is a file of another kind, not a glTF animation (.glb)"),
    ("pvd", "a.pvd", lambda p: p.with_name("a_vtu").write_text("a file"),
     "a_vtu: exists and is a file; expected the name of a directory for the VTU directory"),
    ("glb", "a.glb", lambda p: p.with_name("a.preview.png").write_text("not a PNG"),
     "a.preview.png: exists and is a file of another kind, not a preview (.png)"),
])
def test_animate_over_a_file_of_another_kind_is_refused(results, tmp_path, capsys, fmt, name, make, expected):
    res = work_copy(results, tmp_path)
    make(tmp_path / name)
    before = snapshot(tmp_path)
    assert flexsim(["animate", str(res), "--format", fmt, "-o", str(tmp_path / name)]) == 1
    assert f"{tmp_path}/{expected}" in error_line(capsys)
    assert snapshot(tmp_path) == before


def test_animate_obj_replaces_its_own_earlier_output(results, tmp_path, capsys):
    res = work_copy(results, tmp_path)
    out = tmp_path / "anim"
    assert flexsim(["animate", str(res), "--format", "obj", "-o", str(out), "--frames", "2"]) == 0
    assert flexsim(["animate", str(res), "--format", "obj", "-o", str(out), "--frames", "3"]) == 0
    assert len(list(out.glob("frame_*.obj"))) == 3


# ------------------------------------------------------------------ flexsim plot, beam-sid
@pytest.mark.parametrize("target, expected", [
    ("model.toml", "model.toml: the plot (.png) must have a name ending in .png"),
    ("model.results.h5", "model.results.h5: refusing to write the plot (.png) over the results file "
                         "({d}/model.results.h5); choose another output name"),
    ("notes.png", "notes.png: exists and is a file of another kind, not a plot (.png)"),
])
def test_plot_output_rule(results, tmp_path, capsys, target, expected):
    res = work_copy(results, tmp_path)
    (tmp_path / "notes.png").write_text("text, not a PNG")
    before = snapshot(tmp_path)
    assert flexsim(["plot", str(res), "-o", str(tmp_path / target)]) == 1
    tail = "" if "must have" in expected or "refusing" in expected else \
        "; refusing to overwrite it (remove it or choose another name)"
    assert error_line(capsys) == f"flexsim: error: {tmp_path}/{expected.format(d=tmp_path)}" + tail
    assert snapshot(tmp_path) == before


def test_beam_sid_refuses_a_results_file_and_a_sid_the_model_reads(results, tmp_path, capsys):
    res = work_copy(results, tmp_path)
    model = tmp_path / "crank.toml"
    shutil.copy(REPO / "examples" / "slider_crank" / "model.toml", model)
    before = snapshot(tmp_path)
    assert flexsim(["beam-sid", str(model), "crank", "-o", str(res)]) == 1
    assert error_line(capsys) == (f"flexsim: error: {res}: exists and is a flexsim results file, not a SID "
                                  "file; refusing to overwrite it (remove it or choose another name)")
    engine = tmp_path / "engine.toml"  # a model that reads piston_rod.sid.h5 and has a beam
    shutil.copy(ENGINE / "piston_rod.sid.h5", tmp_path / "piston_rod.sid.h5")
    text = model.read_text()
    engine.write_text(text + '\n[bodies.extra]\ntype = "modal"\nsid = "piston_rod.sid.h5"\n')
    before = snapshot(tmp_path)
    assert flexsim(["beam-sid", str(engine), "crank", "-o", str(tmp_path / "piston_rod.sid.h5")]) == 1
    assert error_line(capsys) == (f"flexsim: error: {tmp_path}/piston_rod.sid.h5: refusing to write the SID "
                                  f"file over the SID file of body 'extra' ({tmp_path}/piston_rod.sid.h5); "
                                  "choose another output name")
    assert snapshot(tmp_path) == before


# ------------------------------------------------------------------ fembs (13.3, 14.11)
def test_fembs_convert_onto_its_input_is_refused(tmp_path, capsys):
    sid = tmp_path / "rod.sid.h5"
    shutil.copy(ENGINE / "piston_rod.sid.h5", sid)
    before = snapshot(tmp_path)
    assert fembs(["convert", str(sid), str(sid)]) == 1
    assert error_line(capsys, "fembs") == (f"fembs: error: {sid}: refusing to write the SID file over the "
                                           f"input SID file ({sid}); choose another output name")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("command", ["convert", "reduce"])
def test_fembs_output_below_a_plain_file_says_so(tmp_path, capsys, monkeypatch, command):
    """``-o plainfile/a.sid.h5`` used to say "directory ... does not exist"."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(ENGINE / "piston_rod.sid.h5", "rod.sid.h5")
    shutil.copy(REPO / "meshes" / "bar.msh", "bar.msh")
    Path("plainfile").write_text("a file")
    args = ["convert", "rod.sid.h5", "plainfile/a.sid.h5"] if command == "convert" else \
        ["reduce", "bar.msh", "-o", "plainfile/a.sid.h5"]
    assert fembs(args) == 1
    assert error_line(capsys, "fembs") == ("fembs: error: plainfile/a.sid.h5: cannot write the SID file: "
                                           "'plainfile' is a file, not a directory")


def test_fembs_reduce_does_not_overwrite_a_results_file(results, tmp_path, capsys):
    res = work_copy(results, tmp_path)
    before = snapshot(tmp_path)
    assert fembs(["reduce", str(REPO / "meshes" / "bar.msh"), "-o", str(res)]) == 1
    assert f"{res}: exists and is a flexsim results file, not a SID file" in error_line(capsys, "fembs")
    assert snapshot(tmp_path) == before


def test_fembs_mesh_does_not_overwrite_a_file_that_is_no_mesh(tmp_path, capsys):
    out = tmp_path / "bar.msh"
    out.write_text("my notes")
    assert fembs(["mesh", "bar", "-o", str(out)]) == 1
    assert error_line(capsys, "fembs") == (f"fembs: error: {out}: exists and is a file of another kind, not a "
                                           "gmsh mesh (.msh); refusing to overwrite it (remove it or choose "
                                           "another name)")
    assert out.read_text() == "my notes"


# ------------------------------------------------------------------ the helper itself
def test_helper_nested_missing_directories_below_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(NotADirectoryError, match=r"'.*/f' is a file, not a directory"):
        check_output_path(tmp_path / "f" / "sub" / "a.h5", "results file", make_parents=True)
    with pytest.raises(FileNotFoundError, match=r"the directory '.*/missing' does not exist"):
        check_output_path(tmp_path / "missing" / "a.h5", "results file")
    assert check_output_path(tmp_path / "missing" / "a.h5", "x", make_parents=True).name == "a.h5"


def test_helper_input_given_by_another_name_is_recognized(tmp_path):
    model = tmp_path / "m.toml"
    model.write_text("x")
    (tmp_path / "link.toml").symlink_to(model)
    with pytest.raises(UnsafeOutputError, match="refusing to write the results file over the model file"):
        check_output_path(tmp_path / "link.toml", "results file", inputs={model: "the model file"})
    with pytest.raises(UnsafeOutputError, match="over an input of this command"):
        check_output_path(tmp_path / "." / "m.toml", "results file", inputs=[model])


def test_study_default_directory_that_is_a_file_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("m.toml").write_text(RIGID.read_text())
    Path("study-m").write_text("my notes")  # the default output directory's name, as a file
    assert flexsim(["study", "precision", "m.toml"]) == 1
    assert error_line(capsys) == (f"flexsim: error: {tmp_path}/study-m: exists and is a file; expected the name "
                                  "of a directory for the study output directory (refusing to replace the file)")
    assert Path("study-m").read_text() == "my notes"

"""``fembs reduce A.msh B.msh ...``: each mesh a task with its own SID and summary; a mesh that
fails is reported and the others finish."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from cli.fembs import main
from fembs_py.sid.io import read_sid


@pytest.fixture(scope="module")
def bars(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    a = d / "a.msh"
    assert main(["mesh", "bar", "-o", str(a), "--size", "0.05"]) == 0
    b = d / "b.msh"
    shutil.copy(a, b)
    return a, b


def test_several_meshes_on_two_workers_one_failing(bars, tmp_path, capsys):
    """A truncated mesh fails in its task; the two good meshes are reduced exactly as one by one
    (the same deterministic pipeline on the same input: frequencies equal to round-off of the
    sparse solver, 1e-9 relative)."""
    pytest.importorskip("distributed")
    a, b = bars
    bad = tmp_path / "broken.msh"
    bad.write_text(a.read_text()[:400])
    out = tmp_path / "sids"
    out.mkdir()
    capsys.readouterr()
    code = main(["reduce", str(a), str(bad), str(b), "--modes", "4", "--no-surface", "--output-dir", str(out),
                 "--workers", "2"])
    text = capsys.readouterr().out
    assert code == 1
    assert f"{bad} FAILED" in text and "3 meshes, 2 reduced, 1 failed" in text
    assert not (out / "broken.sid.h5").exists()
    for name in ("a", "b"):
        assert (out / f"{name}.sid.h5").is_file()
        assert "DOFs" in (out / f"{name}.sid.h5.summary.txt").read_text()
    single = tmp_path / "single.sid.h5"
    assert main(["reduce", str(a), "--modes", "4", "--no-surface", "-o", str(single)]) == 0
    f_one = np.asarray(read_sid(single).eigenfrequencies())
    for name in ("a", "b"):
        np.testing.assert_allclose(np.asarray(read_sid(out / f"{name}.sid.h5").eigenfrequencies()), f_one, rtol=1e-9)


def test_batch_option_errors(bars, tmp_path, capsys):
    a, b = bars
    assert main(["reduce", str(a), str(b), "-o", str(tmp_path / "x.sid.h5")]) == 1
    assert "-o names one SID file but 2 meshes" in capsys.readouterr().err
    assert main(["reduce", str(a), str(b), "--output-dir", str(tmp_path / "nope")]) == 1
    assert "--output-dir" in capsys.readouterr().err
    assert main(["reduce", str(a), str(a)]) == 1
    assert "same SID file" in capsys.readouterr().err
    assert main(["reduce", str(a), str(tmp_path / "missing.msh")]) == 1
    assert "missing.msh" in capsys.readouterr().err
    assert main(["reduce", str(a), str(b), "--workers", "0"]) == 1
    assert "--workers: expected" in capsys.readouterr().err


def test_one_mesh_under_several_variants(bars, tmp_path, capsys):
    """--variants: one SID and summary per option set, named after it; each equal to the single
    reduction with the same options (the same deterministic pipeline on the same input:
    frequencies to the sparse solver's round-off, 1e-9 relative), a variant's --fmax replacing
    the command line's --modes."""
    a, _ = bars
    variants = tmp_path / "variants.toml"
    variants.write_text('[variants.m3]\nmodes = 3\n[variants.root-clamped]\nframe = "root"\n'
                        '[variants.upto]\nfmax = 3000.0\nvalidate = false\n')
    out = tmp_path / "sids"
    out.mkdir()
    capsys.readouterr()
    assert main(["reduce", str(a), "--variants", str(variants), "--modes", "4", "--no-surface",
                 "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 reductions (1 mesh(es) x variants), 3 reduced, 0 failed" in text
    for name, argv in (("m3", ["--modes", "3"]), ("root-clamped", ["--modes", "4", "--frame", "root"]),
                       ("upto", ["--fmax", "3000", "--no-validate"])):
        sid = out / f"a-{name}.sid.h5"
        assert f"[variant {name}]" in (out / f"a-{name}.sid.h5.summary.txt").read_text()
        single = tmp_path / f"single-{name}.sid.h5"
        assert main(["reduce", str(a), *argv, "--no-surface", "-o", str(single)]) == 0
        np.testing.assert_allclose(np.asarray(read_sid(sid).eigenfrequencies()),
                                   np.asarray(read_sid(single).eigenfrequencies()), rtol=1e-9)
    assert len(read_sid(out / "a-m3.sid.h5").eigenfrequencies()) == 3


@pytest.mark.parametrize("body, message", [
    ('[variants.ok]\nmodes = 3\n[variants.bad]\nmode = 6\n', r"\[variants\.bad\]: unknown option 'mode'"),
    ('[variants.bad]\nmodes = "six"\n', r"\[variants\.bad\]: modes expects a whole number, got 'six'"),
    ('[variants.bad]\nmodes = 0\n', r"\[variants\.bad\]: modes must be a positive number"),  # the key, not the flag
    ('[variants."a/b"]\nmodes = 3\n', r"variant's name goes into its SID file name"),
    ('[other]\nmodes = 3\n', r"unknown table or key 'other'"),
    ('modes = [\n', r"cannot read the variants file"),
])
def test_bad_variants_are_refused_before_any_task(bars, tmp_path, capsys, body, message):
    a, _ = bars
    variants = tmp_path / "variants.toml"
    variants.write_text(body)
    capsys.readouterr()
    assert main(["reduce", str(a), "--variants", str(variants), "--output-dir", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert str(variants) in err
    import re

    assert re.search(message, err), err
    assert not list(tmp_path.glob("*.sid.h5")), "no reduction may start"
    assert main(["reduce", str(a), "--variants", str(variants), "-o", str(tmp_path / "x.sid.h5")]) == 1
    assert "-o names one SID file but --variants" in capsys.readouterr().err

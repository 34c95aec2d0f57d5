"""The command line's start-up: help and argument errors need no numerics stack."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize("tool, argv", [
    ("flexsim", ["--help"]), ("flexsim", ["run", "--help"]), ("flexsim", ["animate", "--help"]),
    ("flexsim", ["--version"]), ("fembs", ["--help"]), ("fembs", ["validate", "--help"]),
    ("fembs", ["info", "--help"]),
])
def test_help_imports_no_numpy(tool, argv):
    # every subcommand's parser is built for the help: none may pull numpy, h5py or numba
    code = (
        "import sys\n"
        f"from cli.{tool} import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "bad = [m for m in ('numpy', 'h5py', 'numba', 'scipy') if m in sys.modules]\n"
        "print('IMPORTED', ','.join(bad), file=sys.stderr)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stderr.strip().splitlines()[-1] == "IMPORTED", out.stderr  # nothing after the marker


def test_lazy_package_names_resolve_and_unknown_ones_fail():
    import fembs_py.sid as sid
    import flexsim.animation as anim

    assert sid.read_sid is __import__("fembs_py.sid.io", fromlist=["read_sid"]).read_sid
    assert {"read_sid", "SID", "check_consistency"} <= set(dir(sid))
    assert anim.kelvinlet_kernel.__module__ == "flexsim.animation.kelvinlet"
    with pytest.raises(AttributeError, match="'fembs_py.sid' has no attribute 'nothing'"):
        sid.nothing  # noqa: B018
    with pytest.raises(AttributeError, match="'flexsim.animation' has no attribute 'nothing'"):
        anim.nothing  # noqa: B018


@pytest.mark.parametrize("tool, failing", [("flexsim", ["run", "no-such-model.toml"]),
                                           ("fembs", ["info", "no-such-mesh.msh"])])
def test_the_console_script_skips_the_exit_collection_main_does_not(tool, failing):
    # console_main (the console scripts, python -m cli.TOOL) freezes the heap for the exit
    # (fembs_py.process_exit); main, with argv or on sys.argv, leaves a caller's collector
    # alone, also when the command fails
    code = (
        "import gc, sys\n"
        f"from cli.{tool} import console_main, main\n"
        "main(['--version'])\n"
        f"assert main({failing!r}) == 1\n"
        f"sys.argv = ['{tool}', '--version']\n"
        "main()\n"
        "print('MAIN', gc.isenabled(), gc.get_freeze_count())\n"
        f"sys.argv = ['{tool}'] + {failing!r}\n"
        "assert console_main() == 1\n"
        "print('CONSOLE', gc.isenabled(), gc.get_freeze_count() > 1000)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith(("MAIN", "CONSOLE"))]
    assert lines == ["MAIN True 0", "CONSOLE False True"], out.stdout + out.stderr


def test_last_job_freezes_also_when_the_job_raises():
    # the compile helper and the plot worker end through last_job: a failing job still
    # leaves the process without the exit collection, and its exception goes on
    code = (
        "import gc\n"
        "from fembs_py.process_exit import last_job\n"
        "assert last_job(lambda: 7) == 7 and not gc.isenabled()\n"
        "gc.enable(); gc.unfreeze()\n"
        "try:\n"
        "    last_job(lambda: 1 / 0)\n"
        "except ZeroDivisionError:\n"
        "    print('RAISED', gc.isenabled(), gc.get_freeze_count() > 1000)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "RAISED False True", out.stdout + out.stderr


@pytest.mark.slow
def test_a_run_on_its_own_command_line_writes_whole_files(tmp_path):
    # the process that skips the exit collection (python -m cli.flexsim: console_main) leaves
    # a complete results file and PNG behind, no temporary file, and its summary printed
    import h5py

    model = tmp_path / "m.toml"
    model.write_text(
        "[simulation]\nt_end = 0.2\nintegrator = \"gen-alpha\"\noutput_step = 0.01\n"
        "gravity = [0.0, -9.81, 0.0]\n"
        "[bodies.bob]\ntype = \"rigid\"\nmass = 1.0\ninertia = [0.01, 0.01, 0.01]\n"
        "position = [1.0, 0.0, 0.0]\n"
        "[joints.pivot]\ntype = \"revolute\"\nbody1 = \"world\"\nbody2 = \"bob\"\n"
        "frame2 = \"origin\"\naxis = [0.0, 0.0, 1.0]\n"
        "[outputs]\nplot = true\nsignals = [\"joints.pivot.position\"]\n")
    out = subprocess.run([sys.executable, "-m", "cli.flexsim", "run", str(model)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "m.results.png" in out.stdout  # the summary's last lines, printed before the exit
    with h5py.File(tmp_path / "m.results.h5", "r") as f:
        assert f["stats"].attrs["status"] == "ok"
        assert len(f["time"]) == 21
    png = (tmp_path / "m.results.png").read_bytes()
    assert png.startswith(b"\x89PNG") and png.rstrip().endswith(b"IEND\xaeB`\x82")
    assert not list(tmp_path.glob("*.part*")) and not list(tmp_path.glob(".*"))

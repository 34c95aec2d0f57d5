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

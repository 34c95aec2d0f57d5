"""The solver tests use the small models of the mechanics tests (tests/flexsim/mbs)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mbs"))

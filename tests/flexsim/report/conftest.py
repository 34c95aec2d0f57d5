"""Fixtures of the report tests (the helpers, importable by name, are in ``report_helpers.py``)."""

from __future__ import annotations

from pathlib import Path

import pytest
from report_helpers import write_results


@pytest.fixture
def results(tmp_path) -> Path:
    return write_results(tmp_path)


@pytest.fixture
def failed_results(tmp_path) -> Path:
    return write_results(tmp_path, fail_after=8)

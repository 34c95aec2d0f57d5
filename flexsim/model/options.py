"""Value ranges of the integrator options (``[simulation.options]``, ``Model.run(options=...)``).

The solvers' ``check_options`` checks names and kinds; the ranges here catch a value of the
right kind that no method can use (``rho_inf = 3``), so that it is rejected when the model is
loaded, naming the key, instead of failing the run at t = 0.
"""

from __future__ import annotations

import math
from typing import Mapping

#: option -> (lowest, highest, what is expected); bounds are inclusive, None = unbounded
OPTION_RANGES: Mapping[str, tuple[float | None, float | None, str]] = {
    "rho_inf": (0.0, 1.0, "a spectral radius in [0, 1]"),
    "h_min": (None, None, "a positive step in s"),
    "h_max": (None, None, "a positive step in s"),
    "baumgarte": (0.0, None, "a Baumgarte frequency >= 0 in 1/s"),
    "max_order": (1, 5, "a BDF order in 1..5"),
}

_POSITIVE = ("h_min", "h_max")


def option_range_error(options: Mapping[str, object]) -> tuple[str, str] | None:
    """``(key, message)`` of the first option outside its range, or None if all are valid.

    Parameters
    ----------
    options
        Integrator options whose kinds were already checked (numbers are numbers).
    """
    for key, value in options.items():
        if key not in OPTION_RANGES or not isinstance(value, (int, float)) or isinstance(value, bool):
            continue
        lo, hi, want = OPTION_RANGES[key]
        v = float(value)
        bad = not math.isfinite(v) or (key in _POSITIVE and v <= 0.0)
        bad = bad or (lo is not None and v < lo) or (hi is not None and v > hi)
        if bad:
            return key, f"option {key!r}: expected {want}, got {value!r}"
    h_min, h_max = options.get("h_min"), options.get("h_max")
    if isinstance(h_min, (int, float)) and isinstance(h_max, (int, float)) and h_min > h_max:
        return "h_min", f"option 'h_min' ({h_min} s) is larger than 'h_max' ({h_max} s)"
    return None

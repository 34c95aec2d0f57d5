"""Reading a report page back: the 3D view's JSON and the figures' JSON."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np


def decode(text: str, dtype: str = "<f4") -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype=dtype)


def scene_data(page: Path) -> dict:
    html = page.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="flexsim-scene-data">(.*?)</script>', html, re.S)
    assert m, f"{page}: no 3D view data"
    return json.loads(m.group(1).replace("<\\/", "</"))


def figures(page: Path) -> list[dict]:
    html = page.read_text(encoding="utf-8")
    return [json.loads(m.replace("<\\/", "</")) for m in
            re.findall(r'<script type="application/json" class="flexsim-figure"[^>]*>(.*?)</script>', html, re.S)]


def typed(value: dict) -> np.ndarray:
    """A plotly typed array ``{"dtype", "bdata"}`` as numpy."""
    return decode(value["bdata"], "<" + value["dtype"])

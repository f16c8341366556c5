"""Where every benchmark writes its figures: ``benchmarks/results/<name>.json``, with the machine."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

import forage

RESULTS = Path(__file__).resolve().parent / "results"


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    return {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "forage": forage.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }


def save(name: str, report: dict[str, Any]) -> Path:
    """Merge ``report`` (section -> figures) into ``results/<name>.json`` with the machine; sections
    measured before and not measured now are kept."""
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    figures = json.loads(path.read_text()) if path.exists() else {}
    figures.update(report)
    figures["machine"] = machine()
    path.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"\nwritten to {path}")
    return path

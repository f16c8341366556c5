"""Bit-identity check: hash the complete record of ~20 varied runs, to compare two versions.

    python benchmarks/identity.py --save before.json     # on the old version
    python benchmarks/identity.py --check before.json    # on the new one: lists what changed

Every table of each run (targets, robots, trajectory, events, messages), its plan and its metrics
(all but the wall time) are hashed column by column. Only the columns and metrics the saved file
has are compared, so a version that adds columns or metrics still compares equal on the rest.
Scenarios cover DDSA, MMDF and CPFA, the three layouts, several robot counts and arena sizes, and
every error model; runs marked ``changes`` are allowed to differ (a documented change of
behaviour, e.g. MMDF's planned routes with a capacity above 1).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

# name -> (overrides, allowed to change)
SCENARIOS: dict[str, tuple[dict, bool]] = {
    "ddsa-paper": ({"algorithm": "ddsa", "seed": 0}, False),
    "mmdf-paper": ({"algorithm": "mmdf", "seed": 1}, False),
    "cpfa-paper": ({"algorithm": "cpfa", "seed": 2}, False),
    "ddsa-clustered-6": (
        {
            "algorithm": "ddsa",
            "seed": 3,
            "robots.count": 6,
            "arena.size": 23.1,
            "targets.distribution": "clustered",
        },
        False,
    ),
    "mmdf-clustered-6": (
        {
            "algorithm": "mmdf",
            "seed": 4,
            "robots.count": 6,
            "arena.size": 23.1,
            "targets.distribution": "clustered",
        },
        False,
    ),
    "cpfa-powerlaw-6": (
        {"algorithm": "cpfa", "seed": 5, "robots.count": 6, "targets.distribution": "powerlaw"},
        False,
    ),
    "mmdf-gps": ({"algorithm": "mmdf", "seed": 6, "noise.gps_std": 0.45}, False),
    "ddsa-gps-odometry": (
        {"algorithm": "ddsa", "seed": 7, "noise.gps_std": 0.45, "noise.odometry_drift": 0.05},
        False,
    ),
    "mmdf-loss-blackouts": (
        {"algorithm": "mmdf", "seed": 8, "comms.loss": 0.2, "noise.blackout_fraction": 0.1},
        False,
    ),
    "cpfa-loss-latency": (
        {"algorithm": "cpfa", "seed": 9, "comms.loss": 0.2, "comms.latency": 0.5},
        False,
    ),
    "mmdf-detections": (
        {
            "algorithm": "mmdf",
            "seed": 10,
            "noise.false_detection_rate": 0.001,
            "noise.detection_probability": 0.8,
        },
        False,
    ),
    "mmdf-failures-takeover": (
        {"algorithm": "mmdf", "seed": 11, "failures.rate": 0.5, "failures.takeover": True},
        False,
    ),
    "ddsa-failure-schedule": (
        {"algorithm": "ddsa", "seed": 12, "failures.schedule": [[2, 600.0]]},
        False,
    ),
    "mmdf-capacity-2": ({"algorithm": "mmdf", "seed": 13, "handling.capacity": 2}, True),
    "ddsa-capacity-3": ({"algorithm": "ddsa", "seed": 14, "handling.capacity": 3}, False),
    "cpfa-capacity-2": ({"algorithm": "cpfa", "seed": 15, "handling.capacity": 2}, False),
    "mmdf-20-robots": (
        {
            "algorithm": "mmdf",
            "seed": 16,
            "robots.count": 20,
            "arena.size": 30.0,
            "targets.count": 500,
            "duration": 1200.0,
        },
        False,
    ),
    "ddsa-20-robots": (
        {
            "algorithm": "ddsa",
            "seed": 16,
            "robots.count": 20,
            "arena.size": 30.0,
            "targets.count": 500,
            "duration": 1200.0,
        },
        False,
    ),
    "mmdf-wait-60deg": (
        {
            "algorithm": "mmdf",
            "seed": 17,
            "mmdf.when_all_locked": "wait",
            "mmdf.sector_angle_deg": 60.0,
        },
        False,
    ),
    "mmdf-pass-over-0.5m": (
        {
            "algorithm": "mmdf",
            "seed": 18,
            "mmdf.dropoff": "pass_over",
            "mmdf.search_spacing": 0.5,
            "targets.distribution": "clustered",
        },
        False,
    ),
    "cpfa-12-edge": (
        {
            "algorithm": "cpfa",
            "seed": 19,
            "robots.count": 12,
            "cpfa.dropoff": "edge",
            "duration": 1800.0,
        },
        False,
    ),
    "mmdf-1-robot": (
        {"algorithm": "mmdf", "seed": 20, "robots.count": 1, "duration": 900.0},
        False,
    ),
}
TABLES = ("targets", "robots", "trajectory", "events", "messages")


def _column_hash(series: pd.Series) -> str:
    values = pd.util.hash_pandas_object(series, index=False).to_numpy()
    return hashlib.sha256(values.tobytes()).hexdigest()[:16]


def fingerprint(overrides: dict) -> dict:
    """Column hashes of every table, the plan's hash and each metric's value (JSON text)."""
    import forage

    result = forage.simulate(forage.Scenario().replace(overrides))
    out: dict = {}
    for name in TABLES:
        table = getattr(result, name)
        out[name] = {column: _column_hash(table[column]) for column in table.columns}
    plan = json.dumps(result.plan.to_dict(), sort_keys=True)
    out["plan"] = hashlib.sha256(plan.encode()).hexdigest()[:16]
    out["metrics"] = {
        key: json.dumps(value, sort_keys=True)
        for key, value in result.metrics.items()
        if key != "wall_time_s"
    }
    return out


def compare(saved: dict, now: dict) -> list[str]:
    """What differs between a saved fingerprint and a new one (keys the saved one has)."""
    changed = []
    for name in TABLES:
        for column, digest in saved[name].items():
            if now[name].get(column) != digest:
                changed.append(f"{name}.{column}")
    if saved["plan"] != now["plan"]:
        changed.append("plan")
    for key, value in saved["metrics"].items():
        if not _same_metric(value, now["metrics"].get(key)):
            changed.append(f"metrics.{key}")
    return changed


def _same_metric(saved: str, now: str | None) -> bool:
    """Equal JSON texts; or, for counts by name (such as ``messages`` per topic), equal on the
    names the saved one has, where a name now absent counted 0 (a topic its algorithm lacks)."""
    if now == saved:
        return True
    if now is None:
        return False
    old, new = json.loads(saved), json.loads(now)
    if not (isinstance(old, dict) and isinstance(new, dict)):
        return False
    return all(new.get(name, 0) == count for name, count in old.items())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--save", metavar="FILE.json", help="write the fingerprints here")
    what.add_argument("--check", metavar="FILE.json", help="compare with fingerprints saved here")
    parser.add_argument("--only", nargs="*", help="scenario names (default: all)")
    args = parser.parse_args()
    names = args.only or list(SCENARIOS)
    with np.errstate(over="ignore"):
        prints = {name: fingerprint(SCENARIOS[name][0]) for name in names}
    if args.save:
        Path(args.save).write_text(json.dumps(prints, indent=1, sort_keys=True) + "\n")
        print(f"{len(prints)} runs fingerprinted into {args.save}")
        return 0
    saved = json.loads(Path(args.check).read_text())
    failures = 0
    for name in names:
        changed = compare(saved[name], prints[name])
        allowed = SCENARIOS[name][1]
        status = "identical" if not changed else ("changed (allowed)" if allowed else "CHANGED")
        if changed and not allowed:
            failures += 1
        detail = (
            f": {', '.join(changed[:8])}{' ...' if len(changed) > 8 else ''}" if changed else ""
        )
        print(f"{name:24s} {status}{detail}")
    print(f"{len(names) - failures} of {len(names)} runs as required")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

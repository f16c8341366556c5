"""Campaigns: the file format, seeds and run ids, the statistics, the store, failed runs."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from forage import ConfigError, ResultError, Scenario
from forage.campaign import (
    RUN_METRICS,
    CampaignSpec,
    RunSpec,
    RunStore,
    mean_ci,
    run_campaign,
    run_scenarios,
    run_seed,
    summarize,
)
from forage.campaign.store import DamagedRunError
from forage.campaign.tables import runs_frame

SMALL_BASE = {"duration": 120.0, "targets": {"count": 24}, "recording": {"rate": 0.0}}


def small_spec(grid: dict | None = None, **campaign) -> CampaignSpec:
    return CampaignSpec.from_dict(
        {
            "campaign": {"name": "test", "replicates": 2, "seed": 5, **campaign},
            "base": SMALL_BASE,
            "grid": grid if grid is not None else {"robots.count": [2, 3]},
        }
    )


# ------------------------------------------------------------------------------------- statistics
@pytest.mark.parametrize("confidence", [0.95, 0.99, 0.5])
def test_mean_ci_matches_scipy(confidence):
    data = np.array([26.1, 25.3, 27.0, 24.8, 26.6, 25.9, 23.7, 26.2])
    sem = stats.sem(data)
    low, high = stats.t.interval(confidence, len(data) - 1, loc=data.mean(), scale=sem)
    ci = mean_ci(data, confidence)
    assert ci.n == 8
    assert ci.mean == pytest.approx(data.mean(), abs=1e-12)
    assert ci.std == pytest.approx(data.std(ddof=1), abs=1e-12)
    assert ci.low == pytest.approx(low, abs=1e-12)
    assert ci.high == pytest.approx(high, abs=1e-12)


def test_mean_ci_known_value_and_edge_cases():
    # mean 24, s = 1, t_{0.975, 2} = 4.302653: half width 4.302653 / sqrt(3) = 2.484138
    assert mean_ci([23.0, 25.0, 24.0]).half_width == pytest.approx(2.484138, abs=1e-6)
    assert mean_ci([1.0, math.nan, 3.0]).n == 2  # missing values are left out
    single = mean_ci([4.0])
    assert (single.n, single.mean) == (1, 4.0) and math.isnan(single.half_width)
    assert math.isnan(mean_ci([]).mean)
    assert mean_ci([2.0, 2.0, 2.0]).half_width == 0.0
    with pytest.raises(ValueError):
        mean_ci([1.0, 2.0], confidence=1.0)


def test_summarize_groups_in_order_and_leaves_out_failed_runs():
    rows = [
        {
            "point": p,
            "run_id": f"r{p}{k}",
            "algorithm": a,
            "seed": k,
            "status": s,
            "error": None,
            "delivered": d,
        }
        for p, k, a, s, d in [
            (1, 0, "mmdf", "ok", 10),
            (1, 1, "mmdf", "ok", 14),
            (1, 2, "mmdf", "failed", None),
            (0, 0, "ddsa", "ok", 3),
            (0, 1, "ddsa", "ok", 5),
        ]
    ]
    summary = summarize(
        runs_frame(rows, ["point"]), by=["point", "algorithm"], metrics=["delivered"]
    )
    assert summary["point"].tolist() == [1, 0]
    first = summary.iloc[0]
    assert (first["runs"], first["failed"], first["n"], first["mean"]) == (3, 1, 2, 12.0)
    assert first["ci_half_width"] == pytest.approx(mean_ci([10, 14]).half_width)


# ------------------------------------------------------------------------------ the campaign file
def test_nested_and_dotted_names_mean_the_same():
    nested = CampaignSpec.from_dict(
        {
            "base": {"targets": {"count": 24}},
            "grid": {"robots": {"count": [2, 3]}},
        }
    )
    dotted = CampaignSpec.from_dict(
        {"base": {"targets.count": 24}, "grid": {"robots.count": [2, 3]}}
    )
    assert [r.run_id for r in nested.runs()] == [r.run_id for r in dotted.runs()]


def test_runs_are_ordered_by_point_replicate_algorithm():
    runs = small_spec(algorithms=["mmdf", "ddsa"]).runs()
    assert len(runs) == 2 * 2 * 2
    assert [(r.labels["point"], r.labels["replicate"], r.scenario.algorithm) for r in runs[:4]] == [
        (0, 0, "mmdf"),
        (0, 0, "ddsa"),
        (0, 1, "mmdf"),
        (0, 1, "ddsa"),
    ]
    assert [r.scenario.robots.count for r in runs] == [2] * 4 + [3] * 4
    assert runs[0].scenario.duration == 120.0 and runs[0].scenario.targets.count == 24


def test_points_are_a_product_with_the_grid():
    spec = CampaignSpec.from_dict(
        {
            "campaign": {"algorithms": ["ddsa"]},
            "base": SMALL_BASE,
            "grid": {"mmdf.sector_angle_deg": [15, 30]},
            "points": [
                {"robots.count": 3, "arena.size": 15.0},
                {"robots.count": 6, "arena.size": 23.1},
            ],
        }
    )
    labels = [dict(r.labels) for r in spec.runs()]
    assert spec.grid_parameters == ("mmdf.sector_angle_deg", "robots.count", "arena.size")
    assert [(x["mmdf.sector_angle_deg"], x["robots.count"], x["arena.size"]) for x in labels] == [
        (15.0, 3, 15.0),
        (15.0, 6, 23.1),
        (30.0, 3, 15.0),
        (30.0, 6, 23.1),
    ]


def test_seeds_are_stable_and_paired():
    paired = small_spec().runs()
    assert paired[0].scenario.seed == paired[1].scenario.seed  # ddsa and mmdf of one replicate
    assert paired[0].scenario.seed != paired[2].scenario.seed  # the next replicate
    # The documented derivation, redone here and pinned: a change would change every campaign.
    digest = hashlib.sha256(b'{"algorithm":null,"point":{"robots.count":2}}').digest()
    words = [int.from_bytes(digest[k : k + 4], "big") for k in range(0, 32, 4)]
    state = np.random.SeedSequence(5, spawn_key=(0, *words)).generate_state(1, np.uint64)[0]
    assert paired[0].scenario.seed == run_seed(5, {"robots.count": 2}, 0, None) == int(state) >> 1
    assert paired[0].scenario.seed == 250406282413519437
    unpaired = small_spec(paired=False).runs()
    assert unpaired[0].scenario.seed != unpaired[1].scenario.seed


def test_extending_the_grid_keeps_the_existing_runs():
    before = {r.run_id for r in small_spec().runs()}
    after = {r.run_id for r in small_spec({"robots.count": [2, 3, 4]}).runs()}
    assert before < after and len(after - before) == 4


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"grid": {"robots.count": [2, 2]}}, "same scenario"),
        ({"grid": {"robots.count": 3}}, "non-empty list"),
        ({"grid": {"robots.count": []}}, "non-empty list"),
        ({"grid": {"robots.cuont": [1]}}, "unknown parameter 'robots.cuont'"),
        ({"grid": {"seed": [1, 2]}}, "cannot set seed"),
        (
            {"grid": {"robots.count": [0, 3]}},
            "grid point robots.count = 0: robots.count must be >= 1",
        ),
        ({"base": {"algorithm": "mmdf"}}, "cannot set algorithm"),
        ({"campaign": {"replicates": 0}}, "campaign.replicates must be an integer >= 1"),
        ({"campaign": {"algorithms": ["ddsa", "spfa"]}}, "unknown algorithm 'spfa'"),
        ({"campaign": {"seeds": 3}}, "unknown setting campaign.seeds"),
        ({"grids": {}}, "unknown table [grids]"),
        ({"points": [{"robots.count": 3}, {"arena.size": 20.0}]}, "must set the same parameters"),
        ({"grid": {"robots.count": [3]}, "points": [{"robots.count": 4}]}, "both in [grid] and in"),
    ],
)
def test_bad_campaigns_are_config_errors(data, message):
    with pytest.raises(ConfigError) as error:
        CampaignSpec.from_dict(data)
    assert message in str(error.value)


def test_shipped_campaign_loads_by_name():
    spec = CampaignSpec.load("sweep_robots")
    assert spec.grid_parameters == ("robots.count", "mmdf.sector_angle_deg")
    assert len(spec.runs()) == 4 * 3 * 10 * 2


def test_base_file_and_relative_layout_paths(tmp_path):
    (tmp_path / "layouts").mkdir()
    (tmp_path / "layouts" / "four.csv").write_text("x,y\n2,2\n-2,2\n2,-2\n-3,-3\n")
    Scenario().replace({"duration": 60.0}).save(tmp_path / "base.toml")
    (tmp_path / "campaign.toml").write_text(
        '[campaign]\nbase_file = "base.toml"\nalgorithms = ["ddsa"]\n'
        '[base]\ntargets.distribution = "file"\ntargets.layout_file = "layouts/four.csv"\n'
    )
    run = CampaignSpec.load(tmp_path / "campaign.toml").runs()[0]
    assert run.scenario.duration == 60.0
    assert run.scenario.targets.layout_file == str(tmp_path / "layouts" / "four.csv")


# ----------------------------------------------------------------------------------- the campaign
def test_paired_runs_share_their_layout(tmp_path):
    result = run_campaign(small_spec(), tmp_path / "paired", workers=1, progress=False)
    targets = result.targets.merge(result.runs[["run_id", "point", "replicate", "algorithm"]])
    for _, group in targets.groupby(["point", "replicate"]):
        by_algorithm = {
            a: g.sort_values("target_id")[["x", "y"]].to_numpy()
            for a, g in group.groupby("algorithm")
        }
        assert set(by_algorithm) == {"ddsa", "mmdf"}
        np.testing.assert_array_equal(by_algorithm["ddsa"], by_algorithm["mmdf"])
    layouts = {
        k: g[["x", "y"]].to_numpy().tobytes()
        for k, g in targets.groupby(["point", "replicate", "algorithm"])
    }
    assert len(set(layouts.values())) == 4  # 2 points x 2 replicates, each its own layout
    unpaired = run_campaign(
        small_spec(paired=False), tmp_path / "unpaired", workers=1, progress=False
    )
    first = unpaired.targets[unpaired.targets["run_id"].isin(unpaired.runs["run_id"][:2])]
    xs = [g["x"].to_numpy() for _, g in first.groupby("run_id")]
    assert not np.array_equal(xs[0], xs[1])


def test_tables_and_files(tmp_path):
    result = run_campaign(small_spec(), tmp_path, workers=1, progress=False)
    runs = result.runs
    assert list(runs.columns[:6]) == [
        "point",
        "robots.count",
        "replicate",
        "run_id",
        "algorithm",
        "seed",
    ]
    assert set(RUN_METRICS) <= set(runs.columns)
    assert (runs["status"] == "ok").all() and runs["run_id"].is_unique
    assert len(result.targets) == 24 * len(runs)
    assert list(result.targets.columns[:4]) == ["run_id", "target_id", "x", "y"]
    assert (runs["percent_collected_final"] == 100 * runs["delivered"] / 24).all()
    assert runs["percent_collected_900s"].isna().all()  # the runs last 120 s
    for name in ("runs", "targets", "summary"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / f"{name}.parquet"), getattr(result, name)
        )
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert len(summary) == 2 * 2 * len(result.summary["metric"].unique())
    delivered = result.summary.query("metric == 'delivered' and point == 0 and algorithm == 'ddsa'")
    values = runs.query("point == 0 and algorithm == 'ddsa'")["delivered"].astype(float)
    assert delivered["mean"].item() == pytest.approx(values.mean())
    assert not list(tmp_path.glob("**/*.tmp"))


def test_resume_runs_only_what_is_missing_and_never_mixes(tmp_path):
    first = run_campaign(small_spec(), tmp_path, workers=1, progress=False)
    assert (first.tables.executed, first.tables.already_stored) == (8, 0)
    again = run_campaign(small_spec(), tmp_path, workers=1, progress=False)
    assert (again.tables.executed, again.tables.already_stored) == (0, 8)
    pd.testing.assert_frame_equal(again.runs, first.runs)  # tables of runs just made = as read back
    pd.testing.assert_frame_equal(again.tables.targets, first.tables.targets)
    # A changed campaign on the same store: shared runs are reused, the rest run, nothing mixes.
    changed = run_campaign(
        small_spec({"robots.count": [3, 4]}), tmp_path, workers=1, progress=False
    )
    assert (
        changed.tables.executed,
        changed.tables.already_stored,
        changed.tables.other_stored,
    ) == (4, 4, 4)
    assert set(changed.runs["robots.count"]) == {3, 4} and len(changed.runs) == 8
    reused = first.runs[first.runs["robots.count"] == 3].reset_index(drop=True)
    pd.testing.assert_frame_equal(
        changed.runs[changed.runs["robots.count"] == 3]
        .drop(columns="point")
        .reset_index(drop=True),
        reused.drop(columns="point"),
    )


def test_run_scenarios_with_bare_scenarios(tmp_path):
    scenarios = [
        Scenario().replace({"duration": 60.0, "targets.count": 8, "seed": s}) for s in (1, 2)
    ]
    tables = run_scenarios(scenarios, tmp_path, workers=1, progress=False)
    assert tables.runs["seed"].tolist() == [1, 2] and tables.executed == 2
    with pytest.raises(ConfigError, match="same scenario"):
        run_scenarios([scenarios[0], scenarios[0]], tmp_path, workers=1, progress=False)
    with pytest.raises(ConfigError, match="same labels"):
        run_scenarios([RunSpec(scenarios[0], {"a": 1}), RunSpec(scenarios[1], {"b": 1})], tmp_path)


def test_a_failing_run_is_recorded_and_the_rest_goes_on(tmp_path):
    # A target at x = 6 m lies outside an 11 m arena: that layout cannot be used, the 15 m one can.
    (tmp_path / "layout.csv").write_text("x,y\n6.0,0.0\n2.0,2.0\n-2.0,-3.0\n")
    (tmp_path / "campaign.toml").write_text(
        "[campaign]\nreplicates = 2\n"
        '[base]\nduration = 120.0\ntargets.distribution = "file"\n'
        'targets.layout_file = "layout.csv"\n'
        "[grid]\narena.size = [11.0, 15.0]\n"
    )
    store = tmp_path / "store"
    result = run_campaign(tmp_path / "campaign.toml", store, workers=1, progress=False)
    runs = result.runs
    failed = runs[runs["arena.size"] == 11.0]
    assert (failed["status"] == "failed").all() and len(failed) == 4
    assert failed["error"].str.startswith("LayoutError: ").all()
    assert failed["error"].str.contains("outside the arena").all()
    assert failed["delivered"].isna().all()
    assert (runs.loc[runs["arena.size"] == 15.0, "status"] == "ok").all()
    assert set(result.targets["run_id"]) == set(runs.loc[runs["status"] == "ok", "run_id"])
    rows = result.summary.query("metric == 'delivered'")
    assert rows["failed"].tolist() == [2, 2, 0, 0] and rows["n"].tolist() == [0, 0, 2, 2]
    assert (
        run_campaign(tmp_path / "campaign.toml", store, workers=1, progress=False).tables.executed
        == 0
    )
    retried = run_campaign(
        tmp_path / "campaign.toml", store, workers=1, progress=False, retry_failed=True
    )
    assert retried.tables.executed == 4
    pd.testing.assert_frame_equal(
        retried.runs.drop(columns="wall_time_s"), runs.drop(columns="wall_time_s")
    )


# -------------------------------------------------------------------------------------- the store
def test_store_is_locked_while_in_use(tmp_path):
    with RunStore(tmp_path).open(), pytest.raises(ConfigError, match="in use by another campaign"):
        run_scenarios([Scenario()], tmp_path)


def test_damaged_run_files_are_reported(tmp_path):
    run = small_spec().runs()[0]
    run_scenarios([run], tmp_path, workers=1, progress=False)
    path = RunStore(tmp_path).path(run.run_id)
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ResultError, match="damaged run file"):
        run_scenarios([run], tmp_path, workers=1, progress=False)


def _same_record(a, b) -> bool:
    same_header = (a.run_id, a.scenario, a.status, a.error, a.metrics) == (
        b.run_id,
        b.scenario,
        b.status,
        b.error,
        b.metrics,
    )
    return (
        same_header
        and a.targets.equals(b.targets)
        and list(a.targets.dtypes) == list(b.targets.dtypes)
    )


def test_a_bit_flipped_run_file_is_never_read_as_a_result(tmp_path):
    """Every single-bit flip of a stored run file either leaves what it decodes to unchanged or
    is reported as damaged: never different data, never a raw exception."""
    run = small_spec().runs()[0]
    run_scenarios([run], tmp_path, workers=1, progress=False)
    store = RunStore(tmp_path)
    path = store.path(run.run_id)
    original = path.read_bytes()
    reference = store.read(run.run_id)
    outcomes = {"damaged": 0, "unchanged": 0}
    rng = np.random.default_rng(12)
    for position in rng.choice(len(original) * 8, size=400, replace=False):
        flipped = bytearray(original)
        flipped[position // 8] ^= 1 << (position % 8)
        path.write_bytes(bytes(flipped))
        try:
            record = store.read(run.run_id)
        except DamagedRunError:
            outcomes["damaged"] += 1
            continue
        assert _same_record(record, reference), f"bit {position} changed what the run reads as"
        outcomes["unchanged"] += 1
    assert outcomes["damaged"] > 200, outcomes


def test_a_damaged_run_is_an_error_until_repaired(tmp_path, capsys):
    from forage.cli import main

    config = tmp_path / "c.toml"
    config.write_text(
        '[campaign]\nname = "flip"\nalgorithms = ["ddsa"]\nreplicates = 2\n'
        "[base]\nduration = 120.0\ntargets.count = 24\nrecording.rate = 0.0\n"
    )
    out = tmp_path / "out"
    argv = ["campaign", "--config", str(config), "--out", str(out), "--workers", "1", "--quiet"]
    assert main(argv) == 0
    clean = pd.read_parquet(out / "runs.parquet")
    victim = RunStore(out).path(clean["run_id"][1])
    data = bytearray(victim.read_bytes())
    data[len(data) // 3] ^= 0x10  # inside the targets table's pages
    victim.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.startswith("error: 1 stored run(s) are damaged") and str(victim) in error
    assert error.count("\n") == 1 and "--repair" in error
    assert not (out / "runs.parquet").exists() or pd.read_parquet(out / "runs.parquet").equals(
        clean
    )
    assert main([*argv, "--repair"]) == 0
    assert "(1 run now, 1 already stored" in capsys.readouterr().out
    repaired = pd.read_parquet(out / "runs.parquet")
    pd.testing.assert_frame_equal(
        repaired.drop(columns="wall_time_s"), clean.drop(columns="wall_time_s")
    )


def test_stale_temporary_files_are_cleared(tmp_path):
    stale = Path(tmp_path / "runs")
    stale.mkdir()
    (stale / ".0123456789abcdef.parquet.x1.tmp").write_bytes(b"half a run")
    with RunStore(tmp_path).open() as store:
        assert store.stored_ids() == set()
    assert not list(stale.iterdir())


@pytest.mark.parametrize("cached", [False, True])
def test_the_progress_bar_says_when_the_first_run_waits_for_the_compiler(
    tmp_path, monkeypatch, cached
):
    """No time-left estimate while the engine compiles (it would read an hour): a note instead,
    then the bar, its estimate measured from the first finished run."""
    import io
    import sys

    from forage.campaign import runner

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(runner, "engine_cached", lambda algorithms: cached)
    monkeypatch.setattr(sys, "stderr", Terminal())
    runs = [Scenario().replace({"duration": 60.0, "targets.count": 8, "seed": s}) for s in (1, 2)]
    run_scenarios(runs, tmp_path, workers=1, progress=True)
    shown = sys.stderr.getvalue()
    note = "runs: compiling the engine of ddsa once (under a minute"
    assert (note in shown) == (not cached)
    if not cached:
        assert "0/2 [" in shown.split(note, 1)[1]  # the bar again, after the note


@pytest.mark.parametrize("cached", [False, True])
def test_progress_goes_out_as_lines_when_stderr_is_not_a_terminal(tmp_path, monkeypatch, cached):
    """Into a log file (a CI job, ``2> log``), a campaign says at once that it compiles, and then
    how far it is, as plain lines: never minutes of silence (nor a bar's carriage returns)."""
    import io
    import sys

    from forage.campaign import runner

    monkeypatch.setattr(runner, "engine_cached", lambda algorithms: cached)
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    runs = [Scenario().replace({"duration": 60.0, "targets.count": 8, "seed": s}) for s in (1, 2)]
    run_scenarios(runs, tmp_path, workers=1, progress=True)
    lines = sys.stderr.getvalue().splitlines()
    compiling = [line for line in lines if line.startswith("runs: compiling the engine of ddsa")]
    assert len(compiling) == (0 if cached else 1)
    assert [line.split(",")[0] for line in lines if "/2 run" in line] == [
        "runs: 1/2 run",
        "runs: 2/2 run",
    ]
    assert "\r" not in sys.stderr.getvalue()
    sys.stderr = io.StringIO()
    run_scenarios(runs, tmp_path / "quiet", workers=1, progress=False)
    assert sys.stderr.getvalue() == ""

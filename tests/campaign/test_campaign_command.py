"""``forage campaign``: the happy path, and one ``error:`` line and exit status 2 per mistake."""

from __future__ import annotations

import socket

import pandas as pd
import pytest

from forage.campaign import RunStore, executors
from forage.cli import main

CAMPAIGN = """
[campaign]
name = "cli"
replicates = 2
[base]
duration = 120.0
targets.count = 16
[grid]
robots.count = [2, 3]
"""


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text(CAMPAIGN)
    return path


def run_cli(*argv: str) -> int:
    try:
        return main(list(argv))
    except SystemExit as exit_:  # argparse's own errors
        return int(exit_.code)


def test_campaign_command_runs_and_resumes(config, tmp_path, capsys):
    out = tmp_path / "out"
    assert run_cli("campaign", "--config", str(config), "--out", str(out), "--workers", "1") == 0
    printed = capsys.readouterr().out
    assert "cli: 8 runs (8 run now, 0 already stored, 0 failed)" in printed
    assert "percent collected (mean +- 95% CI)" in printed
    assert len(pd.read_parquet(out / "runs.parquet")) == 8
    assert run_cli("campaign", "--config", str(config), "--out", str(out), "--quiet") == 0
    captured = capsys.readouterr()
    assert "(0 run now, 8 already stored" in captured.out and captured.err == ""


def test_default_output_folder_is_named_after_the_campaign(config, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_cli("campaign", "--config", str(config), "--workers", "1", "--quiet") == 0
    assert (tmp_path / "out" / "cli" / "summary.csv").is_file()


def unused_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def write(tmp_path, text: str) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


ERROR_CASES = {
    "missing file": (lambda tmp: ["--config", str(tmp / "absent.toml")], "no such file"),
    "malformed toml": (
        lambda tmp: ["--config", write(tmp, "[campaign\nname = 1")],
        "malformed TOML",
    ),
    "unreadable": (lambda tmp: ["--config", str(tmp)], "cannot read"),
    "unknown table": (
        lambda tmp: ["--config", write(tmp, "[grids]\nx = 1")],
        "unknown table [grids]",
    ),
    "unknown setting": (
        lambda tmp: ["--config", write(tmp, "[campaign]\nrepeats = 3")],
        "campaign.repeats",
    ),
    "unknown parameter": (
        lambda tmp: ["--config", write(tmp, "[grid]\nrobot.count = [3]")],
        "robot.count",
    ),
    "bad grid value": (
        lambda tmp: ["--config", write(tmp, "[grid]\nrobots.count = [3, -1]")],
        ">= 1",
    ),
    "grid not a list": (lambda tmp: ["--config", write(tmp, "[grid]\nrobots.count = 3")], "list"),
    "bad base value": (lambda tmp: ["--config", write(tmp, "[base]\ndt = -1.0")], "dt must be > 0"),
    "bad algorithm": (
        lambda tmp: ["--config", write(tmp, '[campaign]\nalgorithms = ["x"]')],
        "'x'",
    ),
    "zero workers": (lambda tmp: ["--workers", "0"], "--workers: must be a whole number >= 1"),
    "workers not a number": (lambda tmp: ["--workers", "two"], "--workers: must be a whole number"),
    "unknown executor": (lambda tmp: ["--executor", "slurm"], "invalid choice"),
    "scheduler without dask": (
        lambda tmp: ["--scheduler", "tcp://127.0.0.1:1"],
        "--scheduler needs the dask executor",
    ),
    "scheduler and workers": (
        lambda tmp: ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"],
        "--workers cannot be combined with --scheduler",
    ),
    "no scheduler there": (
        lambda tmp: ["--executor", "dask", "--scheduler", f"tcp://127.0.0.1:{unused_port()}"],
        "cannot connect to the Dask scheduler",
    ),
    "out is a file": (lambda tmp: ["--out", write(tmp, "")], "not a folder"),
}


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_every_mistake_is_one_error_line_and_status_2(case, config, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(executors, "DASK_CONNECT_TIMEOUT_S", 1.0)
    arguments, expected = ERROR_CASES[case]
    argv = [
        "campaign",
        "--config",
        str(config),
        "--out",
        str(tmp_path / "out"),
        *arguments(tmp_path),
    ]
    assert run_cli(*argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert expected in lines[0]
    assert not list(tmp_path.glob("out/runs/*.parquet"))


def test_a_store_in_use_is_an_error(config, tmp_path, capsys):
    with RunStore(tmp_path / "out").open():
        assert run_cli("campaign", "--config", str(config), "--out", str(tmp_path / "out")) == 2
    assert capsys.readouterr().err.startswith("error: ")

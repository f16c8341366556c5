"""The repository stands on its own: a fresh clone passes its tests with nothing beside it, the
package ships every data file it reads, and the tooling's pins are in place."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "src" / "forage"


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def test_nothing_reaches_outside_the_repository():
    """No source, test or README line needs a folder beside the checkout (such as ../shared)."""
    files = [*PACKAGE.rglob("*.py"), *(REPO / "tests").rglob("*.py"), REPO / "README.md"]
    files += [*(REPO / "docs").glob("*.md"), *(REPO / "benchmarks").glob("*.py"), REPO / ".ci/run"]
    outside = ("../shared", "shared/data")
    offending = [
        f"{path.relative_to(REPO)}: {needle}"
        for path in files
        if path != Path(__file__).resolve()
        for needle in outside
        if needle in path.read_text()
    ]
    assert not offending


def test_package_data_lists_every_data_file():
    patterns = _pyproject()["tool"]["setuptools"]["package-data"]["forage"]
    shipped = {path for pattern in patterns for path in PACKAGE.glob(pattern)}
    data = {
        path
        for path in PACKAGE.rglob("*")
        if path.is_file() and path.suffix not in (".py", ".pyc") and "__pycache__" not in path.parts
    }
    assert data and data <= shipped, sorted(str(p.relative_to(PACKAGE)) for p in data - shipped)
    assert (PACKAGE / "py.typed").is_file()


def test_numba_has_an_upper_bound():
    """engine/jit.py patches private Numba internals: every new Numba release must be checked."""
    numba = next(d for d in _pyproject()["project"]["dependencies"] if d.startswith("numba"))
    assert ">=" in numba and "<" in numba.replace("<=", "<")


@pytest.mark.slow
def test_a_fresh_clone_passes_the_tests_that_read_the_maps(tmp_path):
    """A clone into an empty folder (no ../shared beside it) passes the tests that once read the
    Swarmathon maps from there, importing the clone's own forage."""
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout (an unpacked source archive): nothing to clone")
    clone = tmp_path / "forage"
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True, timeout=120)
    assert not (clone.parent / "shared").exists() and not (clone / "tests" / "shared").exists()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "PYTHON"))}
    env["PYTHONPATH"] = str(clone / "src")
    env["NUMBA_DISABLE_JIT"] = "1"  # the clone's engine would compile again (its path differs)
    where = subprocess.run(
        [sys.executable, "-c", "import forage; print(forage.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert Path(where.stdout.strip()).is_relative_to(clone)
    # Every test of the layouts, and those of the command line that read the maps.
    tests = [
        "tests/configuration/test_layouts.py",
        "tests/cli/test_commands.py",
        "tests/project/test_packaging.py",
    ]
    pytest_options = ["-q", "-p", "no:cacheprovider", "-p", "no:xdist", "-m", "not slow"]
    pytest_options += ["-k", "not test_commands or world_layout or user_mistakes"]
    done = subprocess.run(
        [sys.executable, "-m", "pytest", *pytest_options, *tests],
        cwd=clone,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert " passed" in done.stdout and "skipped" not in done.stdout

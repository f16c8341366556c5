"""The algorithm contract: registration through the entry-point group, the check that
rejects malformed algorithms, one compiled loop per algorithm by explicit identity, dependencies
one way, and the example package written outside forage."""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import forage
from forage import Scenario, simulate
from forage.algorithms import registry
from forage.algorithms.contract import DECIDE_ARGUMENTS, Topic, check_module
from forage.configuration import plugins
from forage.errors import ConfigError
from forage.running.assembly import assemble
from forage.running.audit import audit
from forage.running.conformance import check_algorithm, default_check_scenario

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "random-walk-algorithm" / "src"
FORAGE = [sys.executable, "-m", "forage"]


@pytest.fixture
def twins():
    """The two test algorithms registered in this process, then forgotten."""
    registry.register("twin-left", "support.twins.left")
    registry.register("twin-right", "support.twins.right")
    yield
    registry.unregister("twin-left")
    registry.unregister("twin-right")


@pytest.fixture(scope="module")
def example():
    """The example package's algorithm: installed (its entry point), or registered from its
    source folder when this checkout has not installed it."""
    if "random-walk" not in registry.algorithm_names():
        sys.path.insert(0, str(EXAMPLE))
        registry.register("random-walk", "forage_random_walk")
        yield
        registry.unregister("random-walk")
        sys.path.remove(str(EXAMPLE))
    else:
        yield


def test_built_in_algorithms_register_through_the_entry_point_group():
    installed = plugins._installed()
    assert {"cpfa", "ddsa", "mmdf"} <= set(installed)
    assert installed["mmdf"] == "forage.algorithms.mmdf"


def test_two_algorithms_with_identical_records_each_run_their_own_code(twins):
    left = assemble(Scenario().replace({"algorithm": "twin-left", "targets.count": 0}))
    right = assemble(Scenario().replace({"algorithm": "twin-right", "targets.count": 0}))
    assert left.world.memory.dtype == right.world.memory.dtype
    assert left.world.algorithm_params.dtype == right.world.algorithm_params.dtype
    assert left.world.algorithm.dtype != right.world.algorithm.dtype
    runs = {
        name: simulate(Scenario().replace({"algorithm": name, "targets.count": 0, "duration": 2.0}))
        for name in ("twin-left", "twin-right")
    }
    for name, sign in (("twin-left", 1.0), ("twin-right", -1.0)):
        traj = runs[name].trajectory
        robot = traj[traj.robot == 1].sort_values("time")
        turned = np.unwrap(robot.theta.to_numpy())
        assert np.sign(turned[-1] - turned[0]) == sign, name


def test_a_scenario_holds_its_own_algorithm_s_section_and_those_it_is_given(twins):
    scenario = Scenario().replace({"twin-left.rate": 0.25})
    assert scenario.section("twin-left").rate == 0.25
    assert {"ddsa", "twin-left"} <= set(scenario.to_dict())
    assert "twin-right" not in scenario.to_dict() and "mmdf" not in scenario.to_dict()
    assert scenario.section("twin-right").rate == 0.5  # another algorithm's: its defaults
    assert Scenario.from_dict(scenario.to_dict()) == scenario
    assert scenario.replace({"twin-left.rate": 0.5}) == Scenario()  # its defaults: not held


def _broken_entry_point(folder: Path) -> dict[str, str]:
    """An installed package (a distribution's metadata and its module in ``folder``) registering
    algorithm 'broken', whose module fails on import; the environment of a process that sees it."""
    info = folder / "broken_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[forage.algorithms]\nbroken = broken_plugin\n")
    (folder / "broken_plugin.py").write_text("NAME = 'broken'\nSUMMARY = undefined_name\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), *sys.path])}


def test_a_broken_plugin_breaks_only_the_scenarios_that_name_it(tmp_path):
    env = _broken_entry_point(tmp_path)
    names = "from forage.configuration.scenario import algorithm_names as a; print(a())"
    seen = subprocess.run([sys.executable, "-c", names], capture_output=True, text=True, env=env)
    assert "'broken'" in seen.stdout  # installed, and listed without being imported
    named = subprocess.run(
        [*FORAGE, "plan", "--algorithm", "broken", "--robots", "3"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert named.returncode == 2 and "Traceback" not in named.stderr
    lines = named.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: algorithm 'broken'")
    assert "NameError" in lines[0]
    for algorithm in ("ddsa", "mmdf"):  # installed beside it: every other scenario still works
        other = subprocess.run(
            [*FORAGE, "plan", "--algorithm", algorithm, "--robots", "3", "--json"],
            capture_output=True,
            text=True,
            env=env,
        )
        assert other.returncode == 0, other.stderr


# ------------------------------------------------------------------------------- contract check
def _module(**changes):
    """A copy of the twin-left module with some attributes changed (None: deleted)."""
    import support.twins.left as template

    module = types.ModuleType("broken")
    module.__dict__.update({k: v for k, v in vars(template).items() if not k.startswith("__")})
    for key, value in changes.items():
        if value is None:
            delattr(module, key)
        else:
            setattr(module, key, value)
    return module


def _decide_with_one_argument(p):
    return None


def _decide_with_two_arguments_swapped():
    """A decide taking the contract's arguments, but its first two in the other order."""
    names = [name for name, _ in DECIDE_ARGUMENTS]
    names[0], names[1] = names[1], names[0]
    scope: dict = {}
    exec(f"def decide({', '.join(names)}):\n    return None", scope)
    return scope["decide"]


def _intent_decide(o, i):
    return None


def _intent_decide_swapped(i, o):
    return None


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"decide": None}, "decide(...) is missing"),
        ({"decide": _intent_decide}, "decide(o, i) is its start and its end: drop start"),
        (
            {"decide": _intent_decide_swapped, "start": None, "finished": None},
            "named and in this order: o, i",
        ),
        ({"decide": _decide_with_one_argument}, "decide takes 1 arguments"),
        ({"decide": _decide_with_two_arguments_swapped()}, "named and in this order"),
        ({"NAME": "other"}, "NAME is 'other', but it is registered as 'twin-left'"),
        ({"SUMMARY": None}, "SUMMARY must be a str"),
        ({"Params": dict}, "Params must be its scenario section"),
        ({"MODE_NAMES": ()}, "MODE_NAMES must be a non-empty tuple"),
        ({"MODE_ACTIVITY": np.array([0, 1], dtype=np.int8)}, "one entry per mode"),
        ({"MODE_ACTIVITY": np.array([9], dtype=np.int8)}, "must be engine.codes activities"),
        ({"MODE_ACTIVITY": np.array([0], dtype=np.int64)}, "must be an int8 NumPy array"),
        ({"PARAMS": np.dtype(np.float64)}, "PARAMS must be a NumPy record type"),
        ({"MEMORY": None}, None),  # None is allowed: no memory needed
        ({"parameters": None}, "PARAMS is set, so parameters"),
        ({"plan": None}, "plan(scenario) is missing"),
        ({"USES_BUS": "no"}, "USES_BUS must be a bool"),
        ({"HEARS": "yes"}, "HEARS must be a bool"),
        ({"HEARS": True}, "HEARS is True, so USES_BUS must be True"),
        ({"TOPICS": ("found",)}, "TOPICS must be a tuple of forage.algorithms.contract.Topic"),
        ({"TOPICS": (Topic("found", "place"),)}, "TOPICS are declared, so USES_BUS must be True"),
        ({"TOPICS": (Topic("claimed", "target"),), "USES_BUS": True}, "is the engine's"),
        (
            {"TOPICS": (Topic("a", "place"), Topic("a", "robot")), "USES_BUS": True},
            "declared twice",
        ),
        ({"TOPICS": (Topic("found", "sky"),), "USES_BUS": True}, "one of target, robot, place"),
        (
            {"TOPICS": tuple(Topic(f"t{i}", "place") for i in range(11)), "USES_BUS": True},
            "the bus takes at most 10",
        ),
        ({"LAYERS": frozenset({"heat"})}, "LAYERS names heat"),
        ({"LAYERS": frozenset({"sectors"})}, "sector_half_angle(scenario) must give"),
        ({"COLOUR": "blue"}, "COLOUR must be a colour as #rrggbb"),
    ],
)
def test_the_contract_check_rejects_each_kind_of_malformed_algorithm(changes, message):
    module = _module(**changes)
    if "MEMORY" in changes and changes["MEMORY"] is None:
        module.MEMORY = None
        check_module("twin-left", module)  # accepted
        return
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        check_module("twin-left", module)


def test_registration_checks_names_modules_and_the_contract():
    with pytest.raises(ConfigError, match="use lower-case letters"):
        registry.register("Bad Name", "support.twins.left")
    with pytest.raises(ConfigError, match="cannot import no_such_module"):
        registry.register("ghost", "no_such_module")
    assert "ghost" not in registry.algorithm_names()
    with pytest.raises(ConfigError, match="already registered as 'mmdf'"):
        registry.register("mmdf-again", "forage.algorithms.mmdf")
    with pytest.raises(ConfigError, match=r"unknown algorithm 'nope' \(known: .*cpfa.*ddsa.*mmdf"):
        registry.get_algorithm("nope")


def test_the_cli_reports_a_broken_algorithm_in_one_line(tmp_path):
    """An installed package whose module breaks the contract: `forage run` names what is wrong."""
    package = tmp_path / "broken_algorithm.py"
    package.write_text("NAME = 'broken'\nSUMMARY = 'x'\nUSES_BUS = False\n")
    code = (
        f"import sys; sys.path.insert(0, {str(tmp_path)!r})\n"
        "from forage.configuration import plugins\n"
        "plugins._added['broken'] = 'broken_algorithm'\n"
        "from forage.cli import main\n"
        "sys.exit(main(['run', '--algorithm', 'broken', '--duration', '10']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("error: algorithm 'broken'")


# ------------------------------------------------------------------------------ the example
def test_the_example_package_conforms(example):
    check_algorithm("random-walk")


def test_the_example_package_runs_and_collects(example):
    result = simulate(Scenario().replace({"algorithm": "random-walk", "seed": 2}))
    assert result.metrics["delivered"] > 0
    assert math.isclose(result.scenario.section("random-walk").turn_interval, 2.0)


def test_a_package_algorithm_s_shared_state_type_imports_nothing_more_of_it():
    """The compiled-code cache reads the type of every algorithm's shared state whichever runs; for
    MMDF and CPFA that reads their light ``state`` module, not the algorithm (forage.algorithms.lazy),
    while the package still answers for every name of the algorithm."""
    code = (
        "import sys, forage.algorithms.mmdf.state, forage.algorithms.cpfa.state\n"
        "print(sorted(m for m in sys.modules if m.endswith('.algorithm')))\n"
        "from forage.algorithms import mmdf\n"
        "print(mmdf.NAME, 'forage.algorithms.mmdf.algorithm' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert done.stdout.splitlines() == ["[]", "mmdf True"], done.stderr


#: What only the engine does (the drop-off's release, the timed actions): no algorithm names them.
ENGINE_ONLY = {
    "release_cargo",
    "start_action",
    "tick_action",
    "outcome_of",
    "NO_ACTION",
    "PICKING",
    "DROPPING",
    "BACKING",
}


def _names_in(path: Path) -> set[str]:
    """Every identifier a module's code uses: names, attributes and imported names."""
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            names.add(node.id)
        elif isinstance(node, ast.Attribute):
            names.add(node.attr)
        elif isinstance(node, ast.alias):
            names.add(node.name.rsplit(".", 1)[-1])
    return names


def test_no_algorithm_runs_the_engine_s_timed_actions():
    """The engine owns the grasp, the drop-off's release and backing away: the algorithms' modules
    (the learning interface's controlled robots and the example package included) are told their
    outcomes and name none of them; the behaviours library begins a drop-off through the engine."""
    package = Path(forage.__file__).parent
    modules = [
        *(package / "algorithms").rglob("*.py"),
        *(package / "env").rglob("*.py"),
        *EXAMPLE.rglob("*.py"),
    ]
    found = {str(path.relative_to(ROOT)): sorted(_names_in(path) & ENGINE_ONLY) for path in modules}
    assert {path: names for path, names in found.items() if names} == {}
    assert _names_in(package / "engine" / "behaviours.py") & ENGINE_ONLY == set()


def test_an_algorithm_that_reads_the_truth_or_writes_the_engine_s_records_fails_its_check():
    """The contract is enforced on the code: reading a target's true position (in a helper the
    decision calls) and writing the engine's count are each named, with the function and line,
    in the one line check_algorithm fails with, before anything runs."""
    registry.register("twin-cheat", "support.twins.cheat")
    try:
        with pytest.raises(AssertionError) as failed:
            check_algorithm("twin-cheat")
    finally:
        registry.unregister("twin-cheat")
    message = str(failed.value)
    assert "\n" not in message and message.startswith("twin-cheat breaks the contract: ")
    assert (
        "support.twins.cheat._where_it_really_is (line 23) reads target.x (the world's truth)"
        in message
    )
    assert (
        "support.twins.cheat.decide (line 29) writes counters.delivered (the engine's)" in message
    )


def test_a_decision_that_reads_the_records_behind_its_bus_fails_the_audit():
    """``o.bus`` holds the engine's records for the bus queries alone: a decision that reads the
    log's length, a message it has not received or (in a helper) the bus's loss is refused, each
    read named with its function and line; asking the queries is not."""
    registry.register("twin-eavesdrop", "support.twins.eavesdrop")
    try:
        module = registry.get_algorithm("twin-eavesdrop").load()
        found = {str(b) for b in audit(module, default_check_scenario("twin-eavesdrop"))}
    finally:
        registry.unregister("twin-eavesdrop")
    reads = "(the engine's: the bus queries read it)"
    assert found == {
        f"support.twins.eavesdrop._loss (line 23) reads bus.params {reads}",
        f"support.twins.eavesdrop.decide (line 28) reads bus.counters {reads}",
        f"support.twins.eavesdrop.decide (line 30) reads bus.messages {reads}",
    }


def test_cpfa_keeps_the_contract():
    """CPFA (decide(o, i)) reads the message log through the bus queries only."""
    assert audit(registry.get_algorithm("cpfa").load(), default_check_scenario("cpfa")) == []


def test_mmdf_keeps_the_contract():
    """MMDF (decide(o, i)) reads the message log, the reports' index and the other robots'
    records through the bus and claim queries only, and writes none of the engine's records."""
    assert audit(registry.get_algorithm("mmdf").load(), default_check_scenario("mmdf")) == []


def test_the_twins_write_the_true_heading_and_the_audit_says_so(twins):
    """The spinning twins turn by writing their true heading (the controller bypassed): the
    audit sees the read and the write of robot.theta, and nothing else."""
    module = registry.get_algorithm("twin-left").load()
    found = {b.what for b in audit(module, default_check_scenario("twin-left"))}
    assert found == {"reads robot.theta (the world's truth)", "writes robot.theta (the engine's)"}


def test_code_the_audit_cannot_type_fails_the_audit_in_one_line(twins):
    """What Numba cannot type cannot be shown to keep the rule: the audit names the function."""
    from forage.engine.jit import jit

    @jit
    def decide(p, ap, c, view, r, step, n_seen, completed):
        return len(types)  # a Python module: no Numba type

    module = types.SimpleNamespace(**vars(registry.get_algorithm("twin-left").load()))
    module.decide = decide
    (breach,) = audit(module, default_check_scenario("twin-left"))
    assert breach.function.endswith("decide") and "cannot be typed for the audit" in breach.what


def test_a_decision_that_writes_its_observation_or_parameters_fails_its_check():
    """decide(o, i): the observation and the parameters are read-only, the memory and the intent
    are the decision's: the audit names each write of the first two, and nothing else."""
    registry.register("twin-peek", "support.twins.peek")
    try:
        with pytest.raises(AssertionError) as failed:
            check_algorithm("twin-peek")
    finally:
        registry.unregister("twin-peek")
    message = str(failed.value)
    assert "\n" not in message and message.startswith("twin-peek breaks the contract: ")
    breaches = message.removeprefix("twin-peek breaks the contract: ").split("; ")
    assert sorted(breaches) == [
        "support.twins.peek._forget_what_it_saw (line 22) writes observation.n_seen (read-only)",
        "support.twins.peek._forget_what_it_saw (line 23) writes observation.seen_x (read-only)",
        "support.twins.peek.decide (line 29) writes params.rate (read-only)",
    ]


def test_the_example_imports_nothing_of_forage_beyond_the_contract():
    """An outside algorithm needs the contract and its scenario section's parameter types only."""
    tree = ast.parse((EXAMPLE / "forage_random_walk" / "__init__.py").read_text())
    imported = {
        node.module if isinstance(node, ast.ImportFrom) else alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
    }
    assert {m for m in imported if m and m.startswith("forage")} == {
        "forage.algorithms",
        "forage.configuration.params",
    }

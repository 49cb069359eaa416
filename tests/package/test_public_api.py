"""The public API (drake_aob/__init__.py), the how-to guides' port table and Diagram example."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

import drake_aob

HOW_TO = Path(__file__).resolve().parents[2] / "docs" / "how-to"
#: The guide whose table lists the systems of the scenarios' Diagrams and their ports.
PORT_TABLE_GUIDE = HOW_TO / "simulate-the-experiments.md"
#: The guide that builds a loop from the systems, without the scenario layer.
DIAGRAM_GUIDE = HOW_TO / "leafsystems-in-your-own-diagram.md"
NO_DRAKE_LAYERS = ("drake_aob.design.", "drake_aob.tissue.", "drake_aob.motion", "drake_aob.errors")


def fresh_interpreter(code: str) -> str:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout


def test_every_public_name_is_its_modules_object():
    for name, module in drake_aob.PUBLIC_NAMES.items():
        assert getattr(drake_aob, name) is getattr(importlib.import_module(module), name)
    assert set(drake_aob.__all__) == set(drake_aob.PUBLIC_NAMES) <= set(dir(drake_aob))
    with pytest.raises(AttributeError, match="no attribute 'presets'"):
        drake_aob.presets  # noqa: B018


@pytest.mark.slow
def test_importing_the_package_and_its_no_drake_names_loads_no_drake():
    names = [
        name
        for name, module in drake_aob.PUBLIC_NAMES.items()
        if module.startswith(NO_DRAKE_LAYERS)
    ]
    loaded = fresh_interpreter(
        "import sys, drake_aob\n"
        "bare = 'pydrake' in sys.modules\n"
        f"for name in {names!r}: getattr(drake_aob, name)\n"
        "print(bare, 'pydrake' in sys.modules)"
    ).split()
    assert loaded == ["False", "False"]
    assert "design_active_observer" in names and "KelvinBoltzmann" in names


def guide_port_table() -> dict[tuple[str, ...], tuple[set[str], set[str], set[str], set[str]]]:
    """Rows of the guide's port table: classes -> (inputs, optional inputs, outputs, optional
    outputs), the names in backticks, optional ones in brackets."""
    text = PORT_TABLE_GUIDE.read_text()
    table = text[text.index("| system | input ports | output ports | state |") :]
    rows = {}
    for line in table.splitlines()[2:]:
        if not line.startswith("|"):
            break
        system, inputs, outputs, _ = (cell.strip() for cell in line.strip("|").split("|"))
        # The classes: the backticked names before any parenthesis, and the compiled ones.
        classes = re.findall(r"`(\w+)`", system.split("(")[0])
        classes += re.findall(r"compiled: `(\w+)`", system)

        def names(cell: str) -> tuple[set[str], set[str]]:
            optional = set(re.findall(r"\[`(\w+)`", cell)) | set(
                re.findall(r"\[[^\]]*?`(\w+)`[^\]]*\]", cell)
            )
            for group in re.findall(r"\[([^\]]*)\]", cell):
                optional |= set(re.findall(r"`(\w+)`", group))
            return set(re.findall(r"`(\w+)`", cell)) - optional, optional

        rows[tuple(classes)] = (*names(inputs), *names(outputs))
    return rows


def built_systems() -> dict[str, list]:
    """Every system of the scenarios' Diagrams over the configurations that change ports."""
    from drake_aob.scenarios.controllers import apply_controller
    from drake_aob.scenarios.scenario import preset
    from drake_aob.scenarios.sections import RATE_SOURCES, RealisticHeart
    from drake_aob.scenarios.stations import build_closed_loop

    scenarios = []
    for implementation in ("compiled", "python"):
        scenario = preset("static")
        scenario.implementation = implementation
        scenarios.append(scenario)
    for controller in ("aob_periodic", "aob_feedforward", "pi", "impedance"):
        scenarios.append(apply_controller(preset("heart"), controller))
    for controller in ("aob_periodic", "aob_feedforward"):
        # The composed station's systems, which the compiled station runs in one.
        scenario = apply_controller(preset("heart"), controller)
        scenario.implementation = "python"
        scenarios.append(scenario)
    for rates in ("tracked", "estimated", "true"):
        scenario = apply_controller(preset("heart"), "aob_periodic")
        scenario.controller.rates = RATE_SOURCES[rates]()
        scenarios.append(scenario)
    realistic = apply_controller(preset("heart"), "aob_periodic")  # a monitor's heart rate
    realistic.motion = RealisticHeart()
    scenarios.append(realistic)
    scenario = preset("breathing")
    scenario.estimator.enabled, scenario.estimator.parameters = True, "all"
    scenario.faults = ["nan:start=0.5"]
    scenario.safety.enabled = False  # an AOB without the supervisor's ports
    scenarios.append(scenario)
    systems = defaultdict(list)
    for scenario in scenarios:
        scenario.duration, scenario.metrics_start = 1.0, 0.5
        loop = build_closed_loop(scenario)
        for system in every_system(loop.diagram):
            systems[type(system).__name__.split("_")[0]].append(system)
    # The scenarios' AOBs all have anti-windup; one's own need not.
    systems["AobForceController"].append(drake_aob.AobForceController(loop.design))
    return systems


def every_system(diagram):
    """The systems of ``diagram`` and of the Diagrams in it (the stations), depth first."""
    from pydrake.systems.framework import Diagram

    for system in diagram.GetSystems():
        yield system
        if isinstance(system, Diagram):
            yield from every_system(system)


def port_names(system, direction: str) -> set[str]:
    count = system.num_input_ports() if direction == "input" else system.num_output_ports()
    get = system.get_input_port if direction == "input" else system.get_output_port
    return {get(index).get_name() for index in range(count)}


def test_the_guides_port_table_is_the_systems_ports():
    systems = built_systems()
    rows = guide_port_table()
    assert "force_prediction" in rows[("AobForceController",)][2]
    for classes, (inputs, optional_inputs, outputs, optional_outputs) in rows.items():
        instances = [system for name in classes for system in systems[name]]
        assert instances, f"no {classes} in the scenarios' Diagrams"
        for direction, required, optional in (
            ("input", inputs, optional_inputs),
            ("output", outputs, optional_outputs),
        ):
            real = [port_names(system, direction) for system in instances]
            union = set().union(*real)
            if classes == ("MultibodyPlant",):
                assert required <= union  # the ports used, of the plant's many
                continue
            assert required | optional == union, (classes, direction)
            if len(classes) == 1:  # unbracketed: on every instance; bracketed: not
                assert required == set.intersection(*real), (classes, direction)
    listed = {name for classes in rows for name in classes}
    public_systems = {
        name
        for name, module in drake_aob.PUBLIC_NAMES.items()
        if module.startswith("drake_aob.systems.") and name[0].isupper()
    }
    assert public_systems - {"RedesignPolicy", "RetunePolicy"} <= listed


@pytest.mark.slow
def test_the_guides_own_diagram_example_runs_as_written_and_compensates_breathing(capsys):
    (example,) = re.findall(r"```python\n(.*?)```", DIAGRAM_GUIDE.read_text(), flags=re.S)
    exec(compile(example, DIAGRAM_GUIDE.name, "exec"), {})
    low, high = map(float, re.findall(r"([\d.]+) to ([\d.]+) N", capsys.readouterr().out)[0])
    # Against the uncontrolled 2.9 N peak to peak (290 N/m x 10 mm): better than the paper's
    # 87 % compensation, around the 2 N desired.
    assert high - low < (1.0 - 0.87) * 290.0 * 0.010
    assert abs(0.5 * (low + high) - 2.0) < 0.05


def test_the_version_is_the_installed_distributions_and_the_command_lines():
    import tomllib
    from importlib.metadata import version

    project = tomllib.loads((HOW_TO.parents[1] / "pyproject.toml").read_text())["project"]
    assert drake_aob.__version__ == version("drake-aob") == project["version"]
    printed = subprocess.run(
        [sys.executable, "-m", "drake_aob.cli.main", "--version"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert printed == f"drake-aob {drake_aob.__version__}\n"
    # Reading it imports nothing heavy.
    loaded = fresh_interpreter(
        "import sys, drake_aob; drake_aob.__version__; print('numpy' in sys.modules)"
    )
    assert loaded.strip() == "False"

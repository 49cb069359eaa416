"""Shared test fixtures."""

from __future__ import annotations

import functools

import pytest
from hypothesis import settings

from drake_aob.cli.main import main

# CI must give the same verdict on every run: the default profile draws a fixed set of examples.
# `pytest --hypothesis-profile=explore` searches afresh (and found the uncontrollable-plant case).
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=500)
settings.load_profile("deterministic")


@pytest.fixture
def run_cli(capsys):
    """Run ``drake-aob`` in-process: ``run_cli(*argv) -> (exit code, stdout, stderr)``."""

    def run(*argv: str) -> tuple[int, str, str]:
        try:
            code = main(list(argv))
        except SystemExit as exit_:
            code = exit_.code
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


#: The window, s, of the tuning procedure's runs in the tests (:func:`short_tuning_runs`), with
#: errors measured over its second half.
TUNING_WINDOW = 6.0


@pytest.fixture
def short_tuning_runs(monkeypatch):
    """The tuning procedure's runs over :data:`TUNING_WINDOW` instead of 20 s: the design-time
    simulation of each feasible design and ``drake-aob tune``'s Drake confirmation of the winner
    (and its uncontrolled reference). The grid, the margins, the ranking, the confirmation and
    the scenario written are the procedure's own, on shorter runs; the scenario written carries
    that window too."""
    from drake_aob.cli import tune
    from drake_aob.studies import tuning

    monkeypatch.setattr(
        tuning,
        "try_candidate",
        functools.partial(
            tuning.try_candidate, duration=TUNING_WINDOW, metrics_start=TUNING_WINDOW / 2
        ),
    )
    chosen = tune.tuned_scenario

    def shortened(arguments, trial):
        scenario = chosen(arguments, trial)
        scenario.duration, scenario.metrics_start = TUNING_WINDOW, TUNING_WINDOW / 2
        return scenario

    monkeypatch.setattr(tune, "tuned_scenario", shortened)


@pytest.fixture
def refuse_work(monkeypatch):
    """Make any simulation or worker pool fail the test: for errors that must come first."""

    def started(*_, **__):
        raise AssertionError("work started before the input was refused")

    for target in (
        "drake_aob.scenarios.experiment.Simulator",
        "drake_aob.scenarios.experiment.process_pool",
        "drake_aob.studies.comparison.process_pool",
    ):
        monkeypatch.setattr(target, started)


#: The modules whose tests take longest (minutes of simulation each, from a full run's
#: ``--durations``): started first, so that the two test workers, which share the rest out as
#: they go (``--dist worksteal``), end together instead of one waiting on a long last test.
LONGEST_FIRST = (
    "test_docs_commands.py",
    "test_examples.py",
    "test_montecarlo.py",
    "test_periodic.py",
    "test_wheel.py",
    "test_cli_compare.py",
    "test_cli_simulate.py",
    "test_tuning.py",
    "test_hardware.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    def rank(item: pytest.Item) -> int:
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: each module's own order is kept

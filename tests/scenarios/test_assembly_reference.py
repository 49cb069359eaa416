"""Every way of assembling a closed loop logs what it logged before the assembly was redesigned.

``tests/data/assembly_reference.npz`` holds the logs of ``simulate`` for every preset under every
named controller and for the variants the assembly branches on, recorded by
``tests/data/record_assembly_reference.py`` from the commits it names. Each case is rebuilt from
its command line and must log the same signals, of the same rows, with the same values: to
1e-9 N for the forces, and to 1e-9 of a signal's own scale (its peak, at least 1 in its unit)
for the others: room for the last bits that another compiler, Drake or numpy version, or a
compiled kernel doing the same arithmetic in another order, may change; nothing more.

A case runs here for :data:`RUN` of the recorded second and is held to the recording's samples
up to then (its 0.1 s grid to 0.6 s): a loop assembled otherwise logs otherwise from its first
samples, and the events the cases branch on (faults, heart-rate steps) come at 0.2-0.4 s. What
a run logs up to a time does not depend on how long it runs (no source draws ahead for the
whole duration): every case run for the whole second gives the whole recording
(``record_assembly_reference.py``).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from drake_reference import ON_REFERENCE_DRAKE, REFERENCE_DRAKE

from drake_aob.scenarios.experiment import simulate

DATA = Path(__file__).resolve().parents[1] / "data"
REFERENCE = np.load(DATA / "assembly_reference.npz")
META = json.loads(str(REFERENCE["meta"]))
#: Signals in newtons, held to 1e-9 N.
FORCES = ("contact_force", "measured_force", "reading", "tangential_force")
TOLERANCE = 1e-9
#: The simulated time each case runs here, s (the recording's first samples up to then).
RUN = 0.65
#: The cases whose on-line estimation of all three tissue parameters, barely excited in 1 s,
#: grows another Drake's rounding past any rounding tolerance: on Drake 1.58 (Python 3.12)
#: estimator/all_heart_periodic's contact force came 0.059 N from the reference and
#: estimator/all_breathing's excitation 1.3e-3 (its forces within 1e-9 N), and the adaptive
#: controller's (which adapts on that estimate) AOB state 4.5e-4 (heart) and excitation 0.012
#: (7.6e-7 of it, breathing). They are held on the reference's Drake alone; every other case is
#: held to the same tolerance on both.
ILL_CONDITIONED = (
    "estimator/all_breathing",
    "estimator/all_heart_periodic",
    "breathing/aob_feedforward_adaptive",
    "heart/aob_feedforward_adaptive",
)


def _recorder():
    spec = importlib.util.spec_from_file_location(
        "record_assembly_reference", DATA / "record_assembly_reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


RECORDER = _recorder()


def reference_signals(name: str) -> dict[str, tuple[list[int], np.ndarray, np.ndarray]]:
    """``signal -> (full shape, kept times, kept rows)`` of a recorded case."""
    flat, begin, signals = REFERENCE[name], 0, {}
    for signal, (shape, kept) in sorted(META["cases"][name]["signals"].items()):
        times = flat[begin : begin + kept]
        begin += kept
        rows = flat[begin : begin + shape[0] * kept].reshape(shape[0], kept)
        begin += shape[0] * kept
        signals[signal] = (shape, times, rows)
    assert begin == flat.size
    return signals


def test_the_reference_covers_every_preset_and_named_controller():
    from drake_aob.scenarios.controllers import CONTROLLERS
    from drake_aob.scenarios.scenario import PRESETS

    recorded = {tuple(name.split("/")) for name in META["cases"] if name.count("/") == 1}
    assert {(p, c) for p in PRESETS for c in CONTROLLERS} <= recorded
    assert META["duration"] == RECORDER.DURATION


@pytest.mark.parametrize("name", list(META["cases"]))
def test_case_logs_what_it_logged(name, tmp_path):
    if name in ILL_CONDITIONED and not ON_REFERENCE_DRAKE:
        pytest.skip(f"{name}: rounding grown by the estimation; held on Drake {REFERENCE_DRAKE}x")
    case = META["cases"][name]
    scenario = RECORDER.scenario_of(case["argv"], case["files"], tmp_path)
    scenario.duration, scenario.metrics_start = RUN, RUN / 2
    run = simulate(scenario)
    expected = reference_signals(name)
    assert sorted(run.signals) == sorted(expected)
    for signal, (shape, times, rows) in expected.items():
        logged_times, logged = run.signals[signal]
        assert logged.shape[0] == shape[0], signal
        # The recording's grid up to the end of this run (its last sample is the second's).
        early = times <= RUN + 1e-9
        kept = np.minimum(np.searchsorted(logged_times, times[early] - 1e-9), logged_times.size - 1)
        np.testing.assert_allclose(
            logged_times[kept], times[early], rtol=0, atol=1e-12, err_msg=signal
        )
        finite = rows[np.isfinite(rows)]
        scale = 1.0 if signal in FORCES or finite.size == 0 else max(1.0, np.abs(finite).max())
        np.testing.assert_allclose(
            logged[:, kept], rows[:, early], rtol=0, atol=TOLERANCE * scale, err_msg=signal
        )

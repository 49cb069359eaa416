"""Named controllers: a scenario's controller section set as a whole.

``drake-aob simulate --controller NAME`` (and the studies) pick a controller by name; each name
sets the fields of ``controller`` that make it, on top of the preset or scenario file:

* ``aob``: the paper's Active Observer, as the preset has it;
* ``aob_periodic``: the periodic AOB (harmonic oscillators at the heart and respiration rates),
  its default tuning (0.040 s rise time, oscillator covariance 1e-8 per Hz);
* ``aob_feedforward``: the periodic AOB re-tuned for recorded motion (0.030 s, 1e-7 per Hz) with
  the surface-motion feed-forward (jerk PSD 1e5). The tuning is the one of
  ``python examples/recorded_heart.py --tune`` with the best worst-case compensation over the
  test beds among the designs whose whole loop keeps PM >= 30 deg and GM >= 2 on the nominal
  tissue and with beta doubled, trading 0.5 % of it for 8 deg of nominal phase margin;
* ``off``: no force control, the robot holds its depth (the reference of every ratio).
"""

from __future__ import annotations

from collections.abc import Callable

from drake_aob.errors import InvalidParameterError
from drake_aob.scenarios.scenario import Scenario


def _aob(scenario: Scenario) -> None:
    scenario.controller.kind = "aob"


def _aob_periodic(scenario: Scenario) -> None:
    scenario.controller.kind = "aob_periodic"


def _aob_feedforward(scenario: Scenario) -> None:
    controller = scenario.controller
    controller.kind = "aob_periodic"
    controller.periodic.rise_time = 0.030
    controller.periodic.oscillator_covariance_per_hz = 1e-7
    controller.feedforward.enabled = True
    controller.feedforward.jerk_psd = 1e5


def _off(scenario: Scenario) -> None:
    scenario.controller.kind = "off"
    scenario.estimator.enabled = False


#: Controller name -> what it sets.
CONTROLLERS: dict[str, Callable[[Scenario], None]] = {
    "aob": _aob,
    "aob_periodic": _aob_periodic,
    "aob_feedforward": _aob_feedforward,
    "off": _off,
}


def apply_controller(scenario: Scenario, name: str) -> Scenario:
    """Set ``scenario``'s controller to the named one (in place; returned for chaining)."""
    if name not in CONTROLLERS:
        raise InvalidParameterError("controller", name, f"one of {', '.join(CONTROLLERS)}")
    CONTROLLERS[name](scenario)
    return scenario

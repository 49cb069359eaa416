"""Every force controller of the library, built from a kind and its settings.

One place turns ``(kind, settings)`` into a design, for the Drake builder (from a scenario's
``controller`` section) and for the design searches alike:

=================  ========================================================================
kind               design and settings
=================  ========================================================================
``aob``            the paper's AOB on the KB design tissue: a pole (``rise_time``,
                   ``pole_s`` or ``pole_z``), ``qx``, ``qp``, ``r``
``aob_periodic``   the periodic AOB at the given rates: ``rise_time``, ``qx``, ``qp``, ``r``,
                   ``respiration_harmonics``, ``heart_harmonics``,
                   ``oscillator_covariance_per_hz``
``aob_elastic``    the AOB designed on an elastic tissue ``f = k x`` with ``k`` the design
                   tissue's beta (the earlier AOB work's model): the ``aob`` settings
``pi``             :class:`~drake_aob.design.pi_control.PiDesign`: ``proportional_gain``,
                   ``integral_gain``, ``command_limit``
``impedance``      :class:`~drake_aob.design.impedance_control.ImpedanceDesign`: ``mass``,
                   ``damping``, ``stiffness``, ``integral_gain``, ``position_gain``
=================  ========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from drake_aob.design.active_observer import (
    Covariances,
    design_active_observer,
    poles_from_specification,
)
from drake_aob.design.impedance_control import ImpedanceDesign
from drake_aob.design.loop_transfer import ForceController
from drake_aob.design.periodic import PeriodicTuning, design_periodic_aob
from drake_aob.design.pi_control import PiDesign
from drake_aob.design.plant import ContactPlant
from drake_aob.errors import InvalidParameterError
from drake_aob.tissue.models import Elastic

#: The kinds :func:`build_force_controller` knows.
FORCE_CONTROLLER_KINDS = ("aob", "aob_periodic", "aob_elastic", "pi", "impedance")


def _poles(plant: ContactPlant, settings: Mapping[str, float | None]):
    return poles_from_specification(
        plant,
        rise_time=settings.get("rise_time"),
        pole_s=settings.get("pole_s"),
        pole_z=settings.get("pole_z"),
    )


def build_force_controller(
    kind: str,
    plant: ContactPlant,
    settings: Mapping[str, float | None],
    rates: Mapping[str, float] | None = None,
    *,
    with_metrics: bool = True,
) -> ForceController:
    """The design of ``kind`` for the nominal ``plant`` (KB) with ``settings``.

    ``rates`` (Hz, respiration and heart) are the periodic AOB's initial rates.
    """
    if kind in ("aob", "aob_elastic"):
        if kind == "aob_elastic":
            plant = plant.with_tissue(Elastic(k=plant.stiffness))
        covariances = Covariances(settings["qx"], settings["qp"], settings["r"])
        return design_active_observer(
            plant, _poles(plant, settings), covariances, with_metrics=with_metrics
        )
    if kind == "aob_periodic":
        if rates is None:
            raise InvalidParameterError("rates", None, "the respiration and heart rates, Hz")
        tuning = PeriodicTuning(
            int(settings.get("respiration_harmonics", 2)),
            int(settings.get("heart_harmonics", 4)),
            settings["oscillator_covariance_per_hz"],
        )
        return design_periodic_aob(
            plant,
            rates,
            poles=_poles(plant, settings),
            covariances=Covariances(settings["qx"], settings["qp"], settings["r"]),
            tuning=tuning,
        )
    if kind == "pi":
        return PiDesign(
            plant,
            settings["proportional_gain"],
            settings["integral_gain"],
            settings.get("command_limit", math.inf),
        )
    if kind == "impedance":
        return ImpedanceDesign(
            plant,
            settings["mass"],
            settings["damping"],
            settings["stiffness"],
            settings["integral_gain"],
            settings.get("position_gain", 400.0),
        )
    raise InvalidParameterError(
        "controller kind", kind, f"one of {', '.join(FORCE_CONTROLLER_KINDS)}"
    )

"""Robustness to tissue-parameter mismatch (paper Section 4.2.2, Eq. 27, Fig. 8).

The design (``L``, ``N`` and the AOB matrices) stays nominal while the real tissue is
``delta`` times the nominal in one parameter or in all three:

* case ``alpha`` (a): ``alpha_r = delta alpha``;   case ``beta`` (b): ``beta_r = delta beta``;
* case ``gamma`` (c): ``gamma_r = delta gamma``;   case ``all`` (d): all three scaled.

A surface-motion feed-forward (``feedforward``), which reads the tissue model too, stays nominal
with the design and is part of the loop analysed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from drake_aob.design.active_observer import ActiveObserverDesign
from drake_aob.design.loop_transfer import (
    ForceController,
    Margins,
    loop_transfer_function,
    stability_margins,
)
from drake_aob.design.motion_feedforward import MotionFeedforward
from drake_aob.design.plant import ContactPlant
from drake_aob.errors import InvalidParameterError, require_positive
from drake_aob.numerics import single_threaded_blas
from drake_aob.tissue.models import KelvinBoltzmann

MISMATCH_CASES = ("alpha", "beta", "gamma", "all")


def mismatched_tissue(nominal: KelvinBoltzmann, case: str, delta: float) -> KelvinBoltzmann:
    """The real tissue of mismatch ``case`` at factor ``delta`` (> 0)."""
    require_positive("delta", delta)
    if case == "all":
        return KelvinBoltzmann(delta * nominal.alpha, delta * nominal.beta, delta * nominal.gamma)
    if case not in MISMATCH_CASES:
        raise InvalidParameterError("case", case, f"one of {', '.join(MISMATCH_CASES)}")
    return dataclasses.replace(nominal, **{case: delta * getattr(nominal, case)})


@dataclass(frozen=True)
class SweepPoint:
    """Margins of the nominal design against the tissue mismatched by ``delta``."""

    delta: float
    margins: Margins


def mismatch_sweep(
    design: ActiveObserverDesign,
    case: str,
    deltas: Sequence[float],
    feedforward: MotionFeedforward | None = None,
) -> list[SweepPoint]:
    """Margins of ``design`` (kept nominal) for each mismatch factor in ``deltas``."""
    points = []
    with single_threaded_blas():
        for delta in deltas:
            real = design.plant.with_tissue(mismatched_tissue(design.plant.tissue, case, delta))
            margins = stability_margins(loop_transfer_function(design, real, feedforward))
            points.append(SweepPoint(float(delta), margins))
    return points


#: The tissue range the recommended design is held to: each parameter, and all three, from
#: x0.5 to x2 of the design tissue.
WORST_CASE_RANGE = (0.5, 2.0)
#: Mismatch factors evaluated in that range (log-spaced, 1 among them).
WORST_CASE_FACTORS = tuple(float(f) for f in np.geomspace(*WORST_CASE_RANGE, 9))


@dataclass(frozen=True)
class WorstCase:
    """The nominal margins and the worst over a tissue range (:func:`worst_case_margins`).

    Attributes:
        nominal: margins on the design tissue.
        phase_margin_deg, gain_margin: the smallest over every case and factor (a loop unstable
            somewhere has a negative phase margin there).
        phase_margin_at, gain_margin_at: ``(case, factor)`` where each is read.
    """

    nominal: Margins
    phase_margin_deg: float
    gain_margin: float
    phase_margin_at: tuple[str, float]
    gain_margin_at: tuple[str, float]


def worst_case_margins(
    design: ForceController,
    feedforward: MotionFeedforward | None = None,
    *,
    plant: ContactPlant | None = None,
    factors: Sequence[float] = WORST_CASE_FACTORS,
    cases: Sequence[str] = MISMATCH_CASES,
) -> WorstCase:
    """The margins of ``design`` (with its ``feedforward``) on the nominal ``plant`` (default:
    the design's own; a KB plant) and the worst of each over that plant's tissue mismatched by
    every factor in ``factors`` in every case (an unstable loop counts with its negative phase
    margin and a gain margin of 0)."""
    nominal_plant = design.plant if plant is None else plant
    with single_threaded_blas():
        nominal = stability_margins(loop_transfer_function(design, nominal_plant, feedforward))
        at_nominal = ("nominal", 1.0)
        worst = [(nominal.phase_margin_deg, at_nominal), (nominal.gain_margin, at_nominal)]
        for case in cases:
            for factor in factors:
                if factor == 1.0:
                    continue
                tissue = mismatched_tissue(nominal_plant.tissue, case, factor)
                margins = stability_margins(
                    loop_transfer_function(design, nominal_plant.with_tissue(tissue), feedforward)
                )
                phase = margins.phase_margin_deg
                gain = margins.gain_margin if margins.stable else 0.0
                worst[0] = min(worst[0], (phase, (case, float(factor))))
                worst[1] = min(worst[1], (gain, (case, float(factor))))
    return WorstCase(nominal, worst[0][0], worst[1][0], worst[0][1], worst[1][1])


def _spectral_radius(
    design: ActiveObserverDesign,
    case: str,
    delta: float,
    feedforward: MotionFeedforward | None,
) -> float:
    real = design.plant.with_tissue(mismatched_tissue(design.plant.tissue, case, delta))
    return loop_transfer_function(design, real, feedforward).closed_loop_spectral_radius()


def instability_onset(
    design: ActiveObserverDesign,
    case: str,
    *,
    feedforward: MotionFeedforward | None = None,
    upper_limit: float = 100.0,
    lower_limit: float = 0.01,
    samples: int = 200,
) -> tuple[float, float]:
    """The mismatch factors nearest 1 at which the closed loop loses stability.

    Scans ``delta`` geometrically from 1 up to ``upper_limit`` and down to ``lower_limit`` for a
    closed-loop spectral radius >= 1, then refines each crossing by bisection.

    Returns
    -------
    (lower, upper) : tuple of float
        ``upper`` is inf if the loop stays stable up to ``upper_limit``; ``lower`` is 0 if it
        stays stable down to ``lower_limit``.
    """

    def excess(log_delta: float) -> float:
        return _spectral_radius(design, case, math.exp(log_delta), feedforward) - 1.0

    onsets = []
    with single_threaded_blas():
        for limit, none in ((lower_limit, 0.0), (upper_limit, math.inf)):
            onsets.append(_first_unstable(excess, limit, none, samples))
    return onsets[0], onsets[1]


def _first_unstable(excess, limit: float, none: float, samples: int) -> float:
    grid = np.linspace(0.0, math.log(limit), samples)
    previous = grid[0]
    if excess(previous) >= 0.0:
        raise InvalidParameterError(
            "design", "unstable at delta = 1", "a design that is stable on its nominal tissue"
        )
    for log_delta in grid[1:]:
        if excess(log_delta) >= 0.0:
            return math.exp(brentq(excess, previous, log_delta, xtol=1e-10))
        previous = log_delta
    return none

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
from drake_aob.design.loop_transfer import Margins, loop_transfer_function, stability_margins
from drake_aob.design.motion_feedforward import MotionFeedforward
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

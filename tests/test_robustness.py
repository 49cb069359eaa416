"""Mismatch sweeps (drake_aob.design.robustness)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from drake_aob.design.active_observer import Covariances, design_active_observer
from drake_aob.design.loop_transfer import design_margins, loop_transfer_function
from drake_aob.design.plant import ContactPlant
from drake_aob.design.robustness import (
    MISMATCH_CASES,
    instability_onset,
    mismatch_sweep,
    mismatched_tissue,
)
from drake_aob.errors import InvalidParameterError
from drake_aob.tissue.models import KelvinBoltzmann

EQ_24 = ContactPlant.from_parameters(alpha=27.0, beta=190.0, gamma=0.0345)
FIG_8 = design_active_observer(EQ_24, [0.994] * 3, Covariances(1e-5, 1e-4, 1e-3))


def test_mismatch_cases_scale_the_right_parameters():
    nominal = KelvinBoltzmann(27.0, 190.0, 0.0345)
    assert mismatched_tissue(nominal, "alpha", 2.0) == KelvinBoltzmann(54.0, 190.0, 0.0345)
    assert mismatched_tissue(nominal, "beta", 2.0) == KelvinBoltzmann(27.0, 380.0, 0.0345)
    assert mismatched_tissue(nominal, "gamma", 2.0) == KelvinBoltzmann(27.0, 190.0, 0.069)
    assert mismatched_tissue(nominal, "all", 2.0) == KelvinBoltzmann(54.0, 380.0, 0.069)
    with pytest.raises(InvalidParameterError, match="case"):
        mismatched_tissue(nominal, "kv", 2.0)


@pytest.mark.parametrize("case", MISMATCH_CASES)
def test_sweep_at_delta_one_is_the_nominal_design(case):
    (point,) = mismatch_sweep(FIG_8, case, [1.0])
    assert point.margins == design_margins(FIG_8)


def test_beta_mismatch_erodes_the_phase_margin_monotonically():
    points = mismatch_sweep(FIG_8, "beta", np.linspace(1.0, 4.0, 31))
    margins = [p.margins.phase_margin_deg for p in points]
    assert all(later < earlier for earlier, later in itertools.pairwise(margins))


@pytest.mark.parametrize("case", ["alpha", "beta", "gamma"])
def test_instability_onset_is_where_the_spectral_radius_crosses_one(case):
    lower, upper = instability_onset(FIG_8, case)
    assert upper > 4.0  # docs/paper-reading.md: no single-parameter mismatch up to 4x destabilises

    def radius(delta: float) -> float:
        real = EQ_24.with_tissue(mismatched_tissue(EQ_24.tissue, case, delta))
        return loop_transfer_function(FIG_8, real).closed_loop_spectral_radius()

    assert radius(upper * 0.999) < 1.0 < radius(upper * 1.001)
    assert lower == 0.0 or radius(lower * 1.001) < 1.0

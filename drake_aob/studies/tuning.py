"""Automatic tuning: one documented procedure for every controller.

For a controller family, every design of its grid (:func:`family_grid`) is

1. checked on the loop transfer function of its whole loop (:mod:`drake_aob.design.loop_transfer`,
   the code that analyses every controller): PM >= ``min_phase_margin`` and
   GM >= ``min_gain_margin`` on the nominal tissue and on every named mismatched tissue, and a
   stable closed loop with beta doubled (the fairness rule: every controller must survive a
   stiffness twice the design's);
2. if it passes, run by the design-time simulation on each motion (20 s, errors after 5 s,
   0.02 N of sensor noise, seed 0), and scored by its worst compensation ratio over them.

The best score wins; the Drake Diagram then confirms it (``drake-aob tune``). No design is
tuned by hand for one run: the grids below are the whole search.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from drake_aob.design.analytic_simulation import simulate_analytic
from drake_aob.design.loop_transfer import design_margins
from drake_aob.design.plant import ContactPlant
from drake_aob.design.robustness import mismatched_tissue
from drake_aob.errors import DesignError, InvalidParameterError
from drake_aob.motion import SurfaceMotion
from drake_aob.numerics import single_threaded_blas
from drake_aob.studies.design_search import Candidate

#: The families ``drake-aob tune --controller`` searches.
TUNABLE = ("aob", "aob_periodic", "aob_feedforward", "aob_elastic", "pi", "impedance")


def family_grid(family: str) -> list[Candidate]:
    """The documented grid of a family (about 20-50 designs each)."""
    if family in ("aob", "aob_elastic"):
        return [
            Candidate.of(family, rise_time=rise, qp=qp)
            for rise, qp in itertools.product(
                (0.02, 0.03, 0.04, 0.06, 0.08, 0.12), (1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
            )
        ]
    if family in ("aob_periodic", "aob_feedforward"):
        jerks = (None,) if family == "aob_periodic" else (1e4, 1e5, 1e6)
        return [
            Candidate.of(
                "aob_periodic", jerk, rise_time=rise, qp=qp, oscillator_covariance_per_hz=q
            )
            for jerk, rise, qp, q in itertools.product(
                jerks, (0.03, 0.04, 0.06), (1e-10, 1e-8), (1e-9, 1e-8, 1e-7, 1e-6)
            )
        ]
    if family == "pi":
        return [
            Candidate.of("pi", proportional_gain=kp, integral_gain=ki)
            for kp, ki in itertools.product(
                (0.03, 0.1, 0.2, 0.3, 0.5, 1.0), (0.1, 0.3, 1.0, 3.0, 10.0)
            )
        ]
    if family == "impedance":
        return [
            Candidate.of(
                "impedance", mass=mass, damping=damping, stiffness=stiffness, integral_gain=0.5
            )
            for mass, damping, stiffness in itertools.product(
                (0.01, 0.02, 0.05, 0.1), (1.0, 2.0, 3.0, 5.0), (0.0, 50.0, 200.0)
            )
        ]
    raise InvalidParameterError("controller", family, f"one of {', '.join(TUNABLE)}")


@dataclass(frozen=True)
class Constraints:
    """What a tuned design must keep.

    Attributes:
        min_phase_margin: deg, and min_gain_margin: on the nominal tissue and ``mismatches``.
        mismatches: (case, factor) tissues on which the margins must hold too
            (case "alpha", "beta", "gamma" or "all").
        stable_mismatches: (case, factor) tissues on which the loop must be stable.
    """

    min_phase_margin: float = 30.0
    min_gain_margin: float = 2.0
    mismatches: tuple[tuple[str, float], ...] = ()
    stable_mismatches: tuple[tuple[str, float], ...] = (("beta", 2.0),)


@dataclass(frozen=True)
class Motion:
    """A motion to tune on: a name, the motion, and the rates a periodic design assumes."""

    name: str
    motion: SurfaceMotion
    rates: dict[str, float]


@dataclass(frozen=True)
class Trial:
    """One design tried: its margins (nominal first), whether it passed, its score."""

    candidate: Candidate
    margins: dict[str, tuple[float, float, bool]]
    feasible: bool
    compensation: dict[str, float] = field(default_factory=dict)

    @property
    def score(self) -> float:
        """The worst compensation ratio over the motions (-inf when infeasible)."""
        if not self.feasible or not self.compensation:
            return -math.inf
        return min(self.compensation.values())


def try_candidate(
    candidate: Candidate,
    motions: Sequence[Motion],
    constraints: Constraints,
    plant: ContactPlant,
    *,
    duration: float = 20.0,
    metrics_start: float = 5.0,
    noise_std: float = 0.02,
    seed: int = 0,
) -> Trial:
    """Check ``candidate``'s margins (at the first motion's rates) and, if they hold, score it."""
    margins: dict[str, tuple[float, float, bool]] = {}
    try:
        design, feedforward = candidate.build(plant, motions[0].rates)
    except DesignError:
        return Trial(candidate, margins, False)
    feasible = True
    with single_threaded_blas():
        for case, factor in (("beta", 1.0), *constraints.mismatches):
            real = plant.with_tissue(mismatched_tissue(plant.tissue, case, factor))
            m = design_margins(design, real, feedforward)
            margins[f"{case} x{factor:g}"] = (m.phase_margin_deg, m.gain_margin, m.stable)
            feasible &= (
                m.stable
                and m.phase_margin_deg >= constraints.min_phase_margin
                and m.gain_margin >= constraints.min_gain_margin
            )
        for case, factor in constraints.stable_mismatches:
            real = plant.with_tissue(mismatched_tissue(plant.tissue, case, factor))
            m = design_margins(design, real, feedforward)
            margins.setdefault(f"{case} x{factor:g}", (m.phase_margin_deg, m.gain_margin, m.stable))
            feasible &= m.stable
        if not feasible:
            return Trial(candidate, margins, False)
        compensation = {}
        for motion in motions:
            design, feedforward = candidate.build(plant, motion.rates)
            run = simulate_analytic(
                design,
                motion.motion,
                duration=duration,
                metrics_start=metrics_start,
                noise_std=noise_std,
                seed=seed,
                feedforward=feedforward,
            )
            compensation[motion.name] = run.compensation_ratio
    return Trial(candidate, margins, True, compensation)


def tune(
    family: str,
    motions: Sequence[Motion],
    constraints: Constraints = Constraints(),
    plant: ContactPlant | None = None,
    *,
    progress: Callable[[Trial], None] | None = None,
) -> list[Trial]:
    """Every design of ``family``'s grid tried, best first (``progress`` sees each trial)."""
    if not motions:
        raise InvalidParameterError("motions", 0, "at least one motion to tune on")
    plant = plant or ContactPlant.from_parameters(alpha=5.0, beta=290.0, gamma=0.02)
    trials = []
    for candidate in family_grid(family):
        trial = try_candidate(candidate, motions, constraints, plant)
        trials.append(trial)
        if progress is not None:
            progress(trial)
    return sorted(trials, key=lambda trial: trial.score, reverse=True)

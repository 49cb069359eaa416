"""Design-time simulation: the AOB against its own discrete plant model and a surface motion.

No arm and no Drake: the loop of :mod:`drake_aob.design.loop_transfer`, run in time with the
surface motion entering as the input-equivalent disturbance ``d = z_s'' + kv z_s'`` (the surface
displacement shifts the deformation, and ``u = x'' + kv x'``). A 20 s run takes a fraction of a
second, so tuning searches can afford hundreds; the Drake simulation of the same design
(:mod:`drake_aob.scenarios.experiment`) agrees with it closely (the heart-motion compensation of
the paper's design is 50.9 % here and 51.4 % in Drake).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aob.design.active_observer import ActiveObserverDesign, AobController
from drake_aob.errors import require_non_negative, require_positive
from drake_aob.motion import SurfaceMotion


@dataclass(frozen=True)
class AnalyticRun:
    """Force and errors of one design-time run.

    Attributes:
        time: s.
        force: N.
        compensation_ratio: ``1 - p2p(force error) / p2p(uncontrolled error)`` from
            ``metrics_start``, the uncontrolled error being ``beta`` times the surface motion.
    """

    time: np.ndarray
    force: np.ndarray
    compensation_ratio: float


def simulate_analytic(
    design: ActiveObserverDesign,
    motion: SurfaceMotion,
    *,
    duration: float = 20.0,
    metrics_start: float = 5.0,
    desired_force: float = 2.0,
    noise_std: float = 0.02,
    seed: int = 0,
) -> AnalyticRun:
    """Run ``design`` in closed loop with its nominal plant against ``motion``."""
    require_positive("duration", duration, "s")
    require_non_negative("noise_std", noise_std, "N")
    plant = design.plant
    discrete = plant.discrete
    T = plant.sample_period
    count = round(duration / T)
    time = np.arange(count) * T
    displacement, rate = motion.sample(time)
    disturbance = np.gradient(rate, T) + plant.velocity_gain * rate
    noise = noise_std * np.random.default_rng(seed).standard_normal(count)
    controller = AobController(design)
    state = np.zeros(discrete.num_states)
    u = 0.0
    force = np.empty(count)
    for k in range(count):
        state = discrete.Phi @ state + discrete.Gamma * (u + disturbance[k])
        force[k] = discrete.C @ state
        u = controller.step(force[k] + noise[k], desired_force)
    window = time >= metrics_start
    controlled = np.ptp(force[window] - desired_force)
    uncontrolled = plant.tissue.beta * np.ptp(displacement[window])
    return AnalyticRun(time, force, float(1.0 - controlled / uncontrolled))

"""Design-time simulation: the AOB against its own discrete plant model and a surface motion.

No arm and no Drake: the loop of :mod:`drake_aob.design.loop_transfer`, run in time with the
surface motion entering as the input-equivalent disturbance ``d = z_s'' + kv z_s'`` (the surface
displacement shifts the deformation, and ``u = x'' + kv x'``). A 20 s run takes a fraction of a
second, so tuning searches can afford hundreds; the Drake simulation of the same design
(:mod:`drake_aob.scenarios.experiment`) agrees with it closely (the heart-motion compensation of
the paper's design is 50.9 % here and 51.4 % in Drake). With a surface-motion feed-forward the
tool's penetration coordinate it reads is the penetration minus the surface displacement.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drake_aob.design.active_observer import ActiveObserverDesign, AobController
from drake_aob.design.loop_transfer import ForceController
from drake_aob.design.motion_feedforward import FeedforwardController, MotionFeedforward
from drake_aob.design.plant import ContactPlant
from drake_aob.errors import require_non_negative, require_positive
from drake_aob.motion import SurfaceMotion


@dataclass(frozen=True)
class AnalyticRun:
    """Force and errors of one design-time run.

    Attributes:
        time: s.
        force: N.
        compensation_ratio: ``1 - p2p(force error) / p2p(uncontrolled error)`` from
            ``metrics_start``, the uncontrolled error being the real tissue's force under the
            surface motion with the tool held.
        compensation_ratio_rms: the same with RMS errors.
    """

    time: np.ndarray
    force: np.ndarray
    compensation_ratio: float
    compensation_ratio_rms: float


def controller_step(design: ForceController) -> Callable[[float, float, float], float]:
    """``step(y, r, x) -> u`` of a fresh run-time controller for ``design``."""
    if isinstance(design, ActiveObserverDesign):
        controller = AobController(design)
        return lambda measured_force, reference, _: controller.step(measured_force, reference)
    return design.controller().step


def simulate_analytic(
    design: ForceController,
    motion: SurfaceMotion,
    *,
    duration: float = 20.0,
    metrics_start: float = 5.0,
    desired_force: float = 2.0,
    noise_std: float = 0.02,
    seed: int = 0,
    feedforward: MotionFeedforward | None = None,
    real_plant: ContactPlant | None = None,
) -> AnalyticRun:
    """Run ``design`` (any force controller; with its ``feedforward``) against ``motion``.

    The plant is ``real_plant`` (default: the design's nominal plant).
    """
    require_positive("duration", duration, "s")
    require_non_negative("noise_std", noise_std, "N")
    plant = real_plant or design.plant
    discrete = plant.discrete
    T = plant.sample_period
    count = round(duration / T)
    time = np.arange(count) * T
    displacement, rate = motion.sample(time)
    disturbance = np.gradient(rate, T) + plant.velocity_gain * rate
    noise = noise_std * np.random.default_rng(seed).standard_normal(count)
    step = controller_step(design)
    tracker = FeedforwardController(feedforward) if feedforward is not None else None
    state = np.zeros(discrete.num_states)
    # The uncontrolled reference: the tissue's force under the motion alone.
    reference_state = np.zeros(discrete.num_states)
    u = 0.0
    force = np.empty(count)
    uncontrolled = np.empty(count)
    for k in range(count):
        state = discrete.Phi @ state + discrete.Gamma * (u + disturbance[k])
        reference_state = discrete.Phi @ reference_state + discrete.Gamma * disturbance[k]
        force[k] = discrete.C @ state
        uncontrolled[k] = discrete.C @ reference_state
        measured = force[k] + noise[k]
        # The tool's penetration coordinate: the penetration less the surface's displacement.
        tool = discrete.C_penetration @ state - displacement[k]
        u = step(measured, desired_force, tool)
        if tracker is not None:
            u += tracker.step(measured, tool)
    window = time >= metrics_start
    error = force[window] - desired_force
    reference = uncontrolled[window] - uncontrolled[window].mean()
    return AnalyticRun(
        time,
        force,
        float(1.0 - np.ptp(error) / np.ptp(reference)),
        float(1.0 - np.sqrt(np.mean(error**2)) / np.sqrt(np.mean(reference**2))),
    )

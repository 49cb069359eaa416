"""The discrete Active Observer force controller, with optional on-line stiffness re-design."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.design.active_observer import (
    ActiveObserverDesign,
    AobStep,
    aob_update,
    bumpless_estimate,
)
from drake_aob.errors import InvalidParameterError, require_non_negative, require_positive
from drake_aob.tissue.models import KelvinBoltzmann


@dataclass(frozen=True)
class RedesignPolicy:
    """When the controller re-designs itself for a new stiffness estimate.

    Every ``period`` seconds, if the estimate differs from the beta in use by more than
    ``deadband`` (relative), the plant matrices, ``L``, ``N`` and the Kalman gain are recomputed
    for it with the same closed-loop poles, without a bump in ``u``.

    The default period, 0.1 s, is fast against the estimate (which converges within about a
    second and then tracks stiffness that changes as slowly as a probe slides over tissue); one
    re-design costs about 1 ms of Python (mostly the Riccati equation), so at most 1 % of real
    time. The 1 % dead band keeps force-sensor noise in the estimate from triggering re-designs
    that change nothing: a 1 % stiffness error moves the phase margin of the paper's designs by
    0.13-0.22 deg and the gain margin by under 1.5 % (``drake-aob margins --case beta``).
    """

    period: float = 0.1
    deadband: float = 0.01

    def __post_init__(self) -> None:
        require_positive("redesign period", self.period, "s")
        require_non_negative("redesign deadband", self.deadband)


@TemplateSystem.define("AobForceController_")
def AobForceController_(T):
    class Impl(LeafSystem_[T]):
        """Active Observer force controller (paper Section 4), a 1 ms discrete system.

        Its periodic update runs one sample of the design module's AOB
        (:class:`~drake_aob.design.active_observer.AobStep`; for AutoDiffXd the same arithmetic,
        :func:`~drake_aob.design.active_observer.aob_update`) on the state ``[x_hat_a; u]`` and
        holds ``u`` until the next sample. With a re-design policy it also reads a stiffness
        estimate and re-designs for it (:class:`RedesignPolicy`), shifting the active state so
        that ``u`` does not jump.

        Input ports:   measured_force y (N), desired_force r (N),
                       stiffness_estimate beta (N/m; only with a re-design policy)
        Output ports:  control u (m/s^2), state_estimate x_hat (OCF states),
                       active_state H_d d_hat (m/s^2, the input-equivalent disturbance estimate)
        State:         one discrete group [x_hat_a; u; beta in use], updated every T (offset 0)

        Args:
            design: the nominal :class:`ActiveObserverDesign`.
            redesign: optional :class:`RedesignPolicy` (float only).
        """

        def _construct(
            self,
            design: ActiveObserverDesign,
            redesign: RedesignPolicy | None = None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter=converter)
            if redesign is not None and T is not float:
                raise InvalidParameterError(
                    "redesign",
                    "on",
                    "off for AutoDiffXd (the design is float-only: freeze beta to linearise)",
                )
            self.design = design
            self.redesign = redesign
            self._step = AobStep(design)
            self._period = design.plant.sample_period
            self._redesign_every = (
                None if redesign is None else max(1, round(redesign.period / self._period))
            )
            n = design.num_states
            self._n = n
            initial = np.zeros(n + 2)
            initial[n + 1] = design.plant.tissue.beta
            self.DeclareDiscreteState(initial)
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
            self._measured_force = self.DeclareVectorInputPort("measured_force", 1)
            self._desired_force = self.DeclareVectorInputPort("desired_force", 1)
            if redesign is not None:
                self._stiffness_estimate = self.DeclareVectorInputPort("stiffness_estimate", 1)
            state = {self.xd_ticket()}
            self.DeclareVectorOutputPort(
                "control", 1, self._calc_control, prerequisites_of_calc=state
            )
            plant_states = design.plant.discrete.num_states
            self.DeclareVectorOutputPort(
                "state_estimate",
                plant_states,
                self._calc_state_estimate,
                prerequisites_of_calc=state,
            )
            self.DeclareVectorOutputPort(
                "active_state", 1, self._calc_active_state, prerequisites_of_calc=state
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.design, other.redesign, converter=converter)

        def _update(self, context, discrete_state):
            state = context.get_discrete_state_vector().CopyToVector()
            y = self._measured_force.Eval(context)[0]
            r = self._desired_force.Eval(context)[0]
            n = self._n
            beta_in_use = state[n + 1]
            if T is float:
                step = self._step if self._redesign_every is None else self._step_for(beta_in_use)
                new = np.empty(n + 2)
                new[: n + 1] = step(state[: n + 1], y, r)
            else:
                estimate, control = aob_update(self.design, state[:n], state[n], y, r)
                new = np.concatenate([estimate, [control], [beta_in_use]])
            new[n + 1] = beta_in_use
            if self._redesign_every is not None:
                self._maybe_redesign(context, new, r)
            discrete_state.set_value(new)

        def _maybe_redesign(self, context, new, reference):
            sample = round(context.get_time() / self._period)
            if sample % self._redesign_every:
                return
            n = self._n
            estimate = self._stiffness_estimate.Eval(context)[0]
            current = new[n + 1]
            if not abs(estimate - current) > self.redesign.deadband * current or estimate <= 0.0:
                return
            old, fresh = self._design_for(current), self._design_for(float(estimate))
            new[:n] = bumpless_estimate(old, fresh, new[:n], reference)
            new[n + 1] = estimate

        @functools.lru_cache(maxsize=8)  # noqa: B019 (a few designs per system, kept alive)
        def _design_for(self, beta: float) -> ActiveObserverDesign:
            if beta == self.design.plant.tissue.beta:
                return self.design
            nominal = self.design.plant.tissue
            plant = self.design.plant.with_tissue(
                KelvinBoltzmann(alpha=nominal.alpha, beta=beta, gamma=nominal.gamma)
            )
            return self.design.retuned(plant=plant)

        @functools.lru_cache(maxsize=8)  # noqa: B019
        def _step_for(self, beta: float) -> AobStep:
            if beta == self.design.plant.tissue.beta:
                return self._step
            return AobStep(self._design_for(beta))

        def _calc_control(self, context, output):
            output.SetAtIndex(0, context.get_discrete_state_vector().GetAtIndex(self._n))

        def _calc_state_estimate(self, context, output):
            state = context.get_discrete_state_vector().CopyToVector()
            output.SetFromVector(state[: self.design.plant.discrete.num_states])

        def _calc_active_state(self, context, output):
            state = context.get_discrete_state_vector().CopyToVector()
            plant_states = self.design.plant.discrete.num_states
            disturbance = state[plant_states : self._n]
            output.SetAtIndex(0, self.design.disturbance.output @ disturbance)

    return Impl


AobForceController = AobForceController_[None]

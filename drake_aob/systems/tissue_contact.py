"""Contact force of a viscoelastic tissue on the tool tip."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.errors import InvalidParameterError
from drake_aob.tissue.contact import unilateral_contact
from drake_aob.tissue.models import Fractional, TissueModel

#: Stiffness of the tissue at a contact point relative to the model's: ``scale(x, y)``.
StiffnessMap = Callable[[float, float], float]


@TemplateSystem.define("TissueContactForce_")
def TissueContactForce_(T):
    class Impl(LeafSystem_[T]):
        """Contact force of a viscoelastic tissue on the tool tip, unilateral.

        The tissue's rest surface is horizontal at height ``z_s`` (from the disturbance source);
        the tool's penetration is ``z_s - z`` of the tool tip. The force is the tissue model's
        (any model of :mod:`drake_aob.tissue.models`), made unilateral by
        :func:`drake_aob.tissue.contact.unilateral_contact`: it never pulls, contact is lost
        when the tool leaves the tissue's free surface and regained there, where the force is
        zero. With a stiffness map the local stiffness is ``scale(x, y)`` times the model's at
        the tool tip's horizontal position (inhomogeneous tissue).

        Input ports:   tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s),
                       surface_state [z_s; z_s'] (m, m/s)
        Output ports:  contact_force f (N, >= 0), deformation of the tissue (m)
        State:         continuous, the model's state (KB and Maxwell: the lag force w, N); for
                       the fractional model instead one discrete group holding its
                       Grunwald-Letnikov history, updated every ``sample_period``.

        Args:
            model: the simulated tissue model.
            stiffness_map: optional ``scale(x, y)`` of the stiffness at the contact point.
            sample_period: history period of the fractional model, s.
        """

        def _construct(
            self,
            model: TissueModel,
            stiffness_map: StiffnessMap | None = None,
            sample_period: float = 1e-3,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter=converter)
            self.model = model
            self.stiffness_map = stiffness_map
            self.sample_period = sample_period
            self._tool_tip_state = self.DeclareVectorInputPort("tool_tip_state", 6)
            self._surface_state = self.DeclareVectorInputPort("surface_state", 2)
            self._fractional = isinstance(model, Fractional)
            if self._fractional:
                self._weights = model.weights(sample_period)
                # [sum_{j>=1} w_j x_{k+1-j}; x_k, x_{k-1}, ..., x_{k-m+1}]
                self.DeclareDiscreteState(self._weights.size)
                self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0, self._update_history)
                state_ticket = self.xd_ticket()
            elif model.num_states:
                self.DeclareContinuousState(model.num_states)
                state_ticket = self.xc_ticket()
            else:
                state_ticket = self.nothing_ticket()
            # Force, deformation and state derivative come from one evaluation of the contact
            # law, shared by the outputs and the integrator.
            self._contact_law = self.DeclareCacheEntry(
                "contact force, tissue deformation and state derivative",
                ValueProducer(
                    allocate=lambda: AbstractValue.Make((0.0, 0.0, [])), calc=self._calc_contact_law
                ),
                {self._tool_tip_state.ticket(), self._surface_state.ticket(), state_ticket},
            )
            depends = {self._contact_law.ticket()}
            self.DeclareVectorOutputPort(
                "contact_force", 1, self._calc_contact_force, prerequisites_of_calc=depends
            )
            self.DeclareVectorOutputPort(
                "deformation", 1, self._calc_deformation, prerequisites_of_calc=depends
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other.model, other.stiffness_map, other.sample_period, converter=converter
            )

        def _penetration(self, context):
            tool = self._tool_tip_state.Eval(context)
            surface = self._surface_state.Eval(context)
            scale = 1.0
            if self.stiffness_map is not None:
                scale = self.stiffness_map(tool[0], tool[1])
            return surface[0] - tool[2], surface[1] - tool[5], scale

        def _calc_contact_law(self, context, value):
            penetration, rate, scale = self._penetration(context)
            if self._fractional:
                force = self._fractional_force(context, penetration, scale)
                value.set_value((force, penetration, []))
                return
            state = (
                context.get_continuous_state_vector().CopyToVector()
                if self.model.num_states
                else []
            )
            force, derivative, deformation = unilateral_contact(
                self.model, penetration, rate, state, scale
            )
            value.set_value((force, deformation, derivative))

        def _fractional_force(self, context, penetration, scale):
            if not penetration > 0.0:
                return 0.0 * penetration
            history = context.get_discrete_state_vector().GetAtIndex(0)
            force = scale * self.model.G * (self._weights[0] * penetration + history)
            return force if force > 0.0 else 0.0 * force

        def _calc_contact_force(self, context, output):
            output.SetAtIndex(0, self._contact_law.Eval(context)[0])

        def _calc_deformation(self, context, output):
            output.SetAtIndex(0, self._contact_law.Eval(context)[1])

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.get_mutable_vector().SetFromVector(self._contact_law.Eval(context)[2])

        def _update_history(self, context, discrete_state):
            penetration, _, _ = self._penetration(context)
            old = context.get_discrete_state_vector().CopyToVector()
            history = np.empty_like(old)
            history[2:] = old[1:-1]
            history[1] = penetration if penetration > 0.0 else 0.0 * penetration
            # The sum for the next interval: x_k becomes the j = 1 term.
            history[0] = self._weights[1:] @ history[1:]
            discrete_state.set_value(history)

        def initial_state(self, deformation: float = 0.0) -> np.ndarray:
            """The tissue state at rest under a held ``deformation`` (m)."""
            if self._fractional:
                raise InvalidParameterError(
                    "model", "fractional", "a model with a rest state (start unloaded)"
                )
            return np.asarray(self.model.rest_state(deformation), dtype=float)

    return Impl


TissueContactForce = TissueContactForce_[None]

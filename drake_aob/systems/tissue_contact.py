"""Contact force of a viscoelastic tissue on the arm's tool tip."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.errors import InvalidParameterError
from drake_aob.systems.arm import ArmKinematics
from drake_aob.tissue.contact import unilateral_contact
from drake_aob.tissue.models import Fractional, TissueModel

#: Stiffness of the tissue at a contact point relative to the model's: ``scale(x, y)``.
StiffnessMap = Callable[[float, float], float]


class TissueLaw:
    """The tissue model on a contact LeafSystem: its state, and its unilateral force.

    One evaluation for the z-axis contact (:class:`TissueContactForce`) and the 3-D contact
    (:class:`~drake_aob.systems.surface_contact.SurfaceContactForce`), which differ only in
    where the penetration comes from. Constructing it declares the model's state on
    ``system``: continuous for the models that have one (KB and Maxwell: the lag force w, N;
    Prony: one per branch), or for the fractional model one discrete group holding its
    Grunwald-Letnikov history ``[sum_{j>=1} w_j x_{k+1-j}; x_k, x_{k-1}, ..., x_{k-m+1}]``,
    updated every ``sample_period`` from ``deformation_of(context)``.

    Args:
        system: the contact LeafSystem (inside its ``_construct``).
        model: the simulated tissue model.
        stiffness_map: optional ``scale(x, y)`` of the stiffness at the contact point.
        stiffness_schedule: optional ``scale(t)`` of the stiffness in time.
        sample_period: history period of the fractional model, s.
        deformation_of: the tissue deformation the system evaluates in a context, m (read
            by the fractional model's history update).
    """

    def __init__(
        self,
        system,
        model: TissueModel,
        stiffness_map: StiffnessMap | None,
        stiffness_schedule: Callable[[float], float] | None,
        sample_period: float,
        deformation_of: Callable[[Any], Any],
    ) -> None:
        self.model = model
        self.stiffness_map = stiffness_map
        self.stiffness_schedule = stiffness_schedule
        self.sample_period = sample_period
        self.fractional = isinstance(model, Fractional)
        self._deformation_of = deformation_of
        if self.fractional:
            self._weights = model.weights(sample_period)
            system.DeclareDiscreteState(self._weights.size)
            system.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0, self._update_history)
            state_ticket = system.xd_ticket()
        elif model.num_states:
            system.DeclareContinuousState(model.num_states)
            state_ticket = system.xc_ticket()
        else:
            state_ticket = system.nothing_ticket()
        #: What the force depends on besides the system's inputs.
        self.tickets = {state_ticket} | (
            {system.time_ticket()} if stiffness_schedule is not None else set()
        )

    def evaluate(self, context, penetration, rate, x, y) -> tuple[Any, list[Any], Any]:
        """``(force, state_derivative, deformation)`` at a penetration (m) and its rate (m/s),
        the stiffness scaled at the contact point's world ``(x, y)`` (m); see
        :func:`drake_aob.tissue.contact.unilateral_contact`."""
        scale = 1.0
        if self.stiffness_map is not None:
            scale = self.stiffness_map(x, y)
        if self.stiffness_schedule is not None:
            scale = scale * self.stiffness_schedule(context.get_time())
        if self.fractional:
            return self._fractional_force(context, penetration, scale), [], penetration
        continuous = context.get_continuous_state_vector()
        state = [continuous.GetAtIndex(i) for i in range(self.model.num_states)]
        return unilateral_contact(self.model, penetration, rate, state, scale)

    def _fractional_force(self, context, penetration, scale):
        if not penetration > 0.0:
            return 0.0 * penetration
        history = context.get_discrete_state_vector().GetAtIndex(0)
        force = scale * self.model.G * (self._weights[0] * penetration + history)
        return force if force > 0.0 else 0.0 * force

    def _update_history(self, context, discrete_state):
        penetration = self._deformation_of(context)
        old = context.get_discrete_state_vector().CopyToVector()
        history = np.empty_like(old)
        history[2:] = old[1:-1]
        history[1] = penetration if penetration > 0.0 else 0.0 * penetration
        # The sum for the next interval: x_k becomes the j = 1 term.
        history[0] = self._weights[1:] @ history[1:]
        discrete_state.set_value(history)

    def initial_state(self, deformation: float = 0.0) -> np.ndarray:
        """The model's continuous state at rest under a held ``deformation`` (m)."""
        if self.fractional:
            raise InvalidParameterError(
                "model", "fractional", "a model with a rest state (start unloaded)"
            )
        return np.asarray(self.model.rest_state(deformation), dtype=float)


# float and AutoDiffXd only: the arithmetic is not symbolic (Expression is not offered).
@TemplateSystem.define("TissueContactForce_", T_list=[float, AutoDiffXd])
def TissueContactForce_(T):
    class Impl(LeafSystem_[T]):
        """Contact force of a viscoelastic tissue on the tool tip, unilateral, applied as J^T f.

        The tissue's rest surface is horizontal at height ``z_s`` (from the disturbance source);
        the penetration is ``z_s - z`` of the tool tip Eo. The force is the tissue model's (any
        model of :mod:`drake_aob.tissue.models`), made unilateral by
        :func:`drake_aob.tissue.contact.unilateral_contact`: it never pulls, contact is lost
        when the tool leaves the tissue's free surface and regained there, where the force is
        zero. It acts on the tool tip as ``F_Eo_W = [0, 0, f]`` (the tissue pushes the probe
        up), on the arm as the generalized force ``Jv_WEo_W^T F_Eo_W``. With a stiffness map the
        local stiffness is ``scale(x, y)`` times the model's at the tip's horizontal position
        (inhomogeneous tissue).

        Input ports:   arm_state [q; v] (rad, rad/s), surface_state [z_s; z_s'] (m, m/s)
        Output ports:  contact_force f (N, >= 0), generalized_contact_force J^T F_Eo_W (N m),
                       tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s), deformation (m)
        State:         continuous, the model's state (KB and Maxwell: the lag force w, N); for
                       the fractional model instead one discrete group holding its
                       Grunwald-Letnikov history, updated every ``sample_period``.

        Args:
            plant: the finalized arm plant (float; an AutoDiffXd copy is made for AutoDiffXd).
            model: the simulated tissue model.
            stiffness_map: optional ``scale(x, y)`` of the stiffness at the contact point.
            sample_period: history period of the fractional model, s.
            stiffness_schedule: optional ``scale(t)`` of the stiffness in time (an injected
                stiffness jump, :mod:`drake_aob.faults`).
        """

        def _construct(
            self,
            plant,
            model: TissueModel,
            stiffness_map: StiffnessMap | None = None,
            sample_period: float = 1e-3,
            stiffness_schedule: Callable[[float], float] | None = None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter=converter)
            self._source_plant = plant
            self._kinematics = ArmKinematics(plant if T is float else plant.ToScalarType[T]())
            self.model = model
            self.stiffness_map = stiffness_map
            self.stiffness_schedule = stiffness_schedule
            self.sample_period = sample_period
            self._arm_state = self.DeclareVectorInputPort("arm_state", plant.num_multibody_states())
            self._surface_state = self.DeclareVectorInputPort("surface_state", 2)
            self._law = TissueLaw(
                self,
                model,
                stiffness_map,
                stiffness_schedule,
                sample_period,
                lambda context: self._contact.Eval(context)[4],
            )
            # Kinematics and contact law in one evaluation per state, shared by every output and
            # by the integrator: (p, v, J^T F, f, deformation, state derivative).
            self._contact = self.DeclareCacheEntry(
                "tool-tip kinematics and contact law",
                ValueProducer(allocate=lambda: AbstractValue.Make(()), calc=self._calc_contact),
                {self._arm_state.ticket(), self._surface_state.ticket()} | self._law.tickets,
            )
            depends = {self._contact.ticket()}
            self.DeclareVectorOutputPort(
                "contact_force", 1, self._calc_contact_force, prerequisites_of_calc=depends
            )
            self.DeclareVectorOutputPort(
                "generalized_contact_force",
                plant.num_velocities(),
                self._calc_generalized_contact_force,
                prerequisites_of_calc=depends,
            )
            self.DeclareVectorOutputPort(
                "tool_tip_state", 6, self._calc_tool_tip_state, prerequisites_of_calc=depends
            )
            self.DeclareVectorOutputPort(
                "deformation", 1, self._calc_deformation, prerequisites_of_calc=depends
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other._source_plant,
                other.model,
                other.stiffness_map,
                other.sample_period,
                other.stiffness_schedule,
                converter=converter,
            )

        def _calc_contact(self, context, value):
            p_WoEo_W, v_WEo_W, jacobian = self._kinematics.tool_tip(self._arm_state.Eval(context))
            surface = self._surface_state.Eval(context)
            penetration = surface[0] - p_WoEo_W[2]
            rate = surface[1] - v_WEo_W[2]
            if T is float:
                # Python floats: the contact law's scalar arithmetic is several times faster on
                # them than on numpy scalars.
                penetration, rate = float(penetration), float(rate)
            force, derivative, deformation = self._law.evaluate(
                context, penetration, rate, p_WoEo_W[0], p_WoEo_W[1]
            )
            # J^T [0, 0, f] is the Jacobian's z row times f.
            value.set_value(
                (p_WoEo_W, v_WEo_W, jacobian[2] * force, force, deformation, derivative)
            )

        def _calc_contact_force(self, context, output):
            output.SetAtIndex(0, self._contact.Eval(context)[3])

        def _calc_generalized_contact_force(self, context, output):
            output.SetFromVector(self._contact.Eval(context)[2])

        def _calc_tool_tip_state(self, context, output):
            p_WoEo_W, v_WEo_W, *_ = self._contact.Eval(context)
            output.SetFromVector(np.concatenate([p_WoEo_W, v_WEo_W]))

        def _calc_deformation(self, context, output):
            output.SetAtIndex(0, self._contact.Eval(context)[4])

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.get_mutable_vector().SetFromVector(self._contact.Eval(context)[5])

        def initial_state(self, deformation: float = 0.0) -> np.ndarray:
            """The tissue state at rest under a held ``deformation`` (m)."""
            return self._law.initial_state(deformation)

    return Impl


TissueContactForce = TissueContactForce_[None]

"""Tool-tip kinematics of the arm and the mapping of the contact force to joint torques."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.systems.arm import TOOL_TIP_FRAME


@TemplateSystem.define("ToolTipKinematics_")
def ToolTipKinematics_(T):
    class Impl(LeafSystem_[T]):
        """Where the tool tip is, and what the contact force does to the joints.

        The contact is a point force ``F_Eo_W = [0, 0, f]`` on the tool tip Eo along the world z
        axis (the tissue pushes the probe up); its generalized force is ``J^T F_Eo_W`` with the
        translational Jacobian ``Jv_WEo_W``.

        Input ports:   arm_state [q; v] (rad, rad/s), contact_force f (N)
        Output ports:  tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s),
                       generalized_contact_force J^T F_Eo_W (N m)
        State:         none

        Args:
            plant: the finalized arm MultibodyPlant (float); an AutoDiffXd copy is made for
                AutoDiffXd instances.
        """

        def _construct(self, plant, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self._source_plant = plant
            self._plant = plant if T is float else plant.ToScalarType[T]()
            self._context = self._plant.CreateDefaultContext()
            self._frame = self._plant.GetFrameByName(TOOL_TIP_FRAME)
            self._world = self._plant.world_frame()
            nx = plant.num_multibody_states()
            self._arm_state = self.DeclareVectorInputPort("arm_state", nx)
            self._contact_force = self.DeclareVectorInputPort("contact_force", 1)
            # Both outputs need the kinematics of the same arm state: computed once per state.
            self._kinematics = self.DeclareCacheEntry(
                "tool tip position, velocity and Jacobian",
                ValueProducer(
                    allocate=lambda: AbstractValue.Make(np.zeros(3 + 3 + 3 * 3)),
                    calc=self._calc_kinematics,
                ),
                {self._arm_state.ticket()},
            )
            self.DeclareVectorOutputPort(
                "tool_tip_state",
                6,
                self._calc_tool_tip_state,
                prerequisites_of_calc={self._kinematics.ticket()},
            )
            self.DeclareVectorOutputPort(
                "generalized_contact_force",
                plant.num_velocities(),
                self._calc_generalized_contact_force,
                prerequisites_of_calc={self._kinematics.ticket(), self._contact_force.ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._source_plant, converter=converter)

        def _calc_kinematics(self, context, value):
            state = self._arm_state.Eval(context)
            plant = self._plant
            plant.SetPositionsAndVelocities(self._context, state)
            jacobian = plant.CalcJacobianTranslationalVelocity(
                self._context,
                JacobianWrtVariable.kV,
                self._frame,
                np.zeros(3),
                self._world,
                self._world,
            )
            p_WoEo_W = plant.CalcPointsPositions(
                self._context, self._frame, np.zeros(3), self._world
            )[:, 0]
            v_WEo_W = jacobian @ state[plant.num_positions() :]
            value.set_value(np.concatenate([p_WoEo_W, v_WEo_W, jacobian.ravel()]))

        def _calc_tool_tip_state(self, context, output):
            output.SetFromVector(self._kinematics.Eval(context)[:6])

        def _calc_generalized_contact_force(self, context, output):
            force = self._contact_force.Eval(context)[0]
            # J^T [0, 0, f] is the Jacobian's z row (entries 6..8 of the row-major J) times f.
            output.SetFromVector(self._kinematics.Eval(context)[12:15] * force)

    return Impl


ToolTipKinematics = ToolTipKinematics_[None]

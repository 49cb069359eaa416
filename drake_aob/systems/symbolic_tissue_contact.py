"""The tissue contact as one of Drake's C++ systems: a ``SymbolicVectorSystem``.

:class:`~drake_aob.systems.tissue_contact.TissueContactForce` is the readable reference and
takes any model, stiffness map and schedule. The contact runs at every integrator stage, so in
Python it is one of the largest costs per tick; for a homogeneous, unchanging tissue of any
model but the fractional one the same law (the model's own methods, the same
:func:`~drake_aob.tissue.contact.unilateral_contact`) and the tool-tip kinematics of the plant
(``plant.ToSymbolic()``) become expressions that Drake evaluates in C++.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.symbolic import MakeVectorVariable, if_then_else
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Multiplexer, SymbolicVectorSystem

from drake_aob.errors import InvalidParameterError
from drake_aob.systems.arm import TOOL_TIP_FRAME
from drake_aob.tissue.contact import unilateral_contact
from drake_aob.tissue.models import Fractional, TissueModel

#: Output blocks of the symbolic system, in order: name and size.
OUTPUTS = (
    ("contact_force", 1),
    ("generalized_contact_force", 3),
    ("tool_tip_state", 6),
    ("deformation", 1),
)


def supports_symbolic_contact(model: TissueModel) -> bool:
    """Whether :class:`SymbolicTissueContact` can carry ``model``: every model but the
    fractional one, whose law keeps a discrete history."""
    return not isinstance(model, Fractional)


class SymbolicTissueContact(Diagram):
    """The contact of :class:`~drake_aob.systems.tissue_contact.TissueContactForce`, in C++.

    A ``Multiplexer`` of the two inputs feeds a ``SymbolicVectorSystem`` whose state is the
    model's, whose dynamics and output are the unilateral contact law on the tool-tip
    kinematics, and a ``Demultiplexer`` gives the same named outputs.

    Input ports:   arm_state [q; v] (rad, rad/s), surface_state [z_s; z_s'] (m, m/s)
    Output ports:  contact_force f (N, >= 0), generalized_contact_force J^T F_Eo_W (N m),
                   tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s), deformation (m)
    State:         continuous, the model's state; for a stateless law (elastic,
                   Kelvin-Voigt, Hunt-Crossley) one constant placeholder: a symbolic system
                   without state aborts in a diagram with continuous state (pydrake 1.51)

    Args:
        plant: the finalized arm plant (float), with three velocities.
        model: the simulated tissue model (see :func:`supports_symbolic_contact`).
    """

    def __init__(self, plant: MultibodyPlant, model: TissueModel) -> None:
        super().__init__()
        if not supports_symbolic_contact(model):
            raise InvalidParameterError("model", model.name, "a model without a discrete history")
        self.model = model
        num_states = plant.num_multibody_states()
        arm_state = MakeVectorVariable(num_states, "x")
        surface_state = MakeVectorVariable(2, "s")
        state = MakeVectorVariable(max(model.num_states, 1), "w")

        # numpy's object-array products of Expressions raise spurious 'invalid value' warnings.
        with np.errstate(invalid="ignore"):
            symbolic_plant = plant.ToSymbolic()
            context = symbolic_plant.CreateDefaultContext()
            symbolic_plant.SetPositionsAndVelocities(context, arm_state)
            frame = symbolic_plant.GetFrameByName(TOOL_TIP_FRAME)
            world = symbolic_plant.world_frame()
            origin = np.zeros(3)
            p_WoEo_W = symbolic_plant.CalcPointsPositions(context, frame, origin, world)[:, 0]
            jacobian = symbolic_plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, frame, origin, world, world
            )
            v_WEo_W = jacobian @ arm_state[plant.num_positions() :]
            force, derivative, deformation = unilateral_contact(
                model,
                surface_state[0] - p_WoEo_W[2],
                surface_state[1] - v_WEo_W[2],
                state[: model.num_states],
                where=if_then_else,
            )
            if not model.num_states:
                derivative = [0.0 * state[0]]  # the placeholder stays where it starts
            output = np.concatenate(
                [[force], jacobian[2] * force, p_WoEo_W, v_WEo_W, [deformation]]
            )

        builder = DiagramBuilder()
        inputs = builder.AddNamedSystem("contact_inputs", Multiplexer([num_states, 2]))
        law = builder.AddNamedSystem(
            "symbolic_contact_law",
            SymbolicVectorSystem(
                state=state,
                input=np.concatenate([arm_state, surface_state]),
                dynamics=np.asarray(derivative),
                output=output,
            ),
        )
        sizes = [size for _, size in OUTPUTS]
        outputs = builder.AddNamedSystem("contact_outputs", Demultiplexer(sizes))
        builder.Connect(inputs.get_output_port(), law.get_input_port())
        builder.Connect(law.get_output_port(), outputs.get_input_port())
        builder.ExportInput(inputs.get_input_port(0), "arm_state")
        builder.ExportInput(inputs.get_input_port(1), "surface_state")
        for index, (name, _) in enumerate(OUTPUTS):
            builder.ExportOutput(outputs.get_output_port(index), name)
        builder.BuildInto(self)
        self.set_name("tissue_contact")

    def initial_state(self, deformation: float = 0.0) -> np.ndarray:
        """The tissue state at rest under a held ``deformation`` (m) (the placeholder: 0)."""
        return np.asarray(self.model.rest_state(deformation) or [0.0], dtype=float)

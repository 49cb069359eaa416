"""The tissue contact as Drake's C++ systems: the law a ``SymbolicVectorSystem``.

:class:`~drake_aob.systems.tissue_contact.TissueContactForce` is the readable reference and
takes any model, stiffness map and schedule. The contact runs at every integrator stage, so in
Python it is one of the largest costs per tick; for a homogeneous, unchanging tissue of any
model but the fractional one the same law (the model's own methods, the same
:func:`~drake_aob.tissue.contact.unilateral_contact`) becomes expressions that Drake evaluates
in C++, on the tool-tip kinematics of the plant as expressions too (``plant.ToSymbolic()``:
exact, and cheap on the 3-DOF arm) or sampled once a period (:class:`ToolTipSampler`): a 7-DOF
arm's kinematics as expressions cost milliseconds an evaluation.
"""

from __future__ import annotations

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.symbolic import MakeVectorVariable, if_then_else
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    Demultiplexer,
    LinearTransformDensity,
    Multiplexer,
    SymbolicVectorSystem,
)

from drake_aob.errors import InvalidParameterError
from drake_aob.systems.arm import TOOL_TIP_FRAME, ArmKinematics
from drake_aob.tissue.contact import unilateral_contact
from drake_aob.tissue.models import Fractional, TissueModel


def _contact_law(model: TissueModel, state, penetration, rate) -> tuple:
    """``(force, state derivative, deformation)`` of the unilateral law as Expressions of the
    model's ``state`` variables (one placeholder for a stateless law, which stays where it
    starts), the penetration (m) and its rate (m/s)."""
    force, derivative, deformation = unilateral_contact(
        model, penetration, rate, state[: model.num_states], where=if_then_else
    )
    if not model.num_states:
        derivative = [0.0 * state[0]]
    return force, derivative, deformation


def _law_system(model: TissueModel, tip, height, rate) -> SymbolicVectorSystem:
    """The unilateral law as a symbolic system: input ``[tip; z_s; z_s']`` (the tool tip's
    variables ``tip``, of which ``height`` and ``rate`` are its z and z', m and m/s; the
    surface's height and rate), output ``[f (N); deformation (m)]``, the model's state."""
    surface_state = MakeVectorVariable(2, "s")
    state = MakeVectorVariable(max(model.num_states, 1), "w")
    force, derivative, deformation = _contact_law(
        model, state, surface_state[0] - height, surface_state[1] - rate
    )
    return SymbolicVectorSystem(
        state=state,
        input=np.concatenate([tip, surface_state]),
        dynamics=np.asarray(derivative),
        output=[force, deformation],
    )


def _kinematics_system(arm_state, outputs: list, placeholder: str) -> SymbolicVectorSystem:
    """Expressions of the arm state as a symbolic system, with one constant placeholder state
    (a symbolic system without state aborts in a diagram with continuous state, pydrake 1.51)."""
    constant = MakeVectorVariable(1, placeholder)
    return SymbolicVectorSystem(
        state=constant, input=arm_state, dynamics=[0.0 * constant[0]], output=outputs
    )


def _export_contact(builder: DiagramBuilder, law, J_z, tool_tip_state, n: int) -> None:
    """The contact's outputs, by name, from the ``law`` system (:func:`_law_system`), the output
    port ``J_z`` (the tool tip's z row of its translational Jacobian, n entries) and the output
    port ``tool_tip_state``; the generalized force ``J_z^T f`` is Drake's matrix-times-vector
    with the matrix an input."""
    add, connect = builder.AddNamedSystem, builder.Connect
    outputs = add("contact_outputs", Demultiplexer([1, 1]))
    connect(law.get_output_port(), outputs.get_input_port())
    # The distribution is unused: only w_out = A w_in is evaluated.
    generalized = add(
        "generalized_force", LinearTransformDensity(RandomDistribution.kGaussian, 1, n)
    )
    connect(J_z, generalized.get_input_port_A())
    connect(outputs.get_output_port(0), generalized.get_input_port_w_in())
    builder.ExportOutput(outputs.get_output_port(0), "contact_force")
    builder.ExportOutput(generalized.get_output_port_w_out(), "generalized_contact_force")
    builder.ExportOutput(tool_tip_state, "tool_tip_state")
    builder.ExportOutput(outputs.get_output_port(1), "deformation")


class ToolTipSampler(LeafSystem):
    """The tool tip's kinematics sampled from the plant once a period, as the affine maps a
    C++ system applies between samples.

    At the sample ``q_s`` the tool tip's position is p_s and its translational Jacobian J;
    until the next, ``[p; v] = A [q; v] + b`` with ``A = blockdiag(J, J)`` and
    ``b = [p_s - J q_s; 0]`` (exact at the sample), and the generalized force of a force F_z
    along world z is ``J_z^T F_z``.

    Input ports:   arm_state [q; v] (rad, rad/s)
    Output ports:  tool_tip_map [A (6 x 2n, column-major); b (6); J_z^T (n)], the state
                   (m, m/s, rad)
    State:         one discrete group, the output, updated every ``sample_period``; it starts
                   at the plant's default positions, at rest

    Args:
        plant: the finalized arm plant (float).
        sample_period: s.
    """

    def __init__(self, plant: MultibodyPlant, sample_period: float) -> None:
        super().__init__()
        self._kinematics = ArmKinematics(plant)
        self._num_positions = n = plant.num_positions()
        self._arm_state = self.DeclareVectorInputPort("arm_state", 2 * n)
        # The output's entries that an update writes, in place (the rest stay zero): A
        # column-major is its columns one after another, J^T twice on the block diagonal.
        self._map = np.zeros(sum(self.blocks))
        columns = self._map[: 12 * n].reshape(2 * n, 6)
        self._position_columns, self._velocity_columns = columns[:n, :3], columns[n:, 3:]
        self._offset, self._along_z = self._map[12 * n : 12 * n + 3], self._map[12 * n + 6 :]
        default = np.concatenate([plant.GetDefaultPositions(), np.zeros(n)])
        state = self.DeclareDiscreteState(BasicVector(self.sample(default)))
        self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0, self._update_sample)
        self.DeclareStateOutputPort("tool_tip_map", state)

    @property
    def blocks(self) -> list[int]:
        """The sizes of the output's blocks: A, b, J_z^T."""
        n = self._num_positions
        return [12 * n, 6, n]

    def sample(self, arm_state: np.ndarray) -> np.ndarray:
        """The output at ``arm_state`` (this system's own array, overwritten by the next)."""
        p_WoEo_W, _, J = self._kinematics.tool_tip(arm_state)
        self._position_columns[:] = self._velocity_columns[:] = J.T
        self._offset[:] = p_WoEo_W - J @ arm_state[: self._num_positions]
        self._along_z[:] = J[2]
        return self._map

    def _update_sample(self, context, discrete_state) -> None:
        discrete_state.set_value(self.sample(self._arm_state.Eval(context)))


def supports_symbolic_contact(model: TissueModel) -> bool:
    """Whether :class:`SymbolicTissueContact` can carry ``model``: every model but the
    fractional one, whose law keeps a discrete history."""
    return not isinstance(model, Fractional)


class SymbolicTissueContact(Diagram):
    """The contact of :class:`~drake_aob.systems.tissue_contact.TissueContactForce`, in C++.

    A ``SymbolicVectorSystem`` whose state is the model's and whose dynamics and output are
    the unilateral contact law on the tool tip's height and its rate, fed through a
    ``Multiplexer``; its outputs leave through a ``Demultiplexer`` with the same names, and the
    generalized force ``J_z^T f`` is a ``LinearTransformDensity`` (Drake's matrix-times-vector
    with the matrix an input).

    Without a ``sample_period`` the tool-tip kinematics are the plant's as expressions in the arm
    state: exact, for the 3-DOF arm (a 7-DOF arm's cost milliseconds an evaluation:
    ``docs/results.md``, Benchmarks). Drake evaluates a symbolic system's outputs together and
    each expression anew wherever it appears, so the kinematics are two systems of their own: the
    height, its rate and ``J_z``, which every integrator stage needs, and the tool tip's whole
    state, which only its readers need (the controller and the loggers, once a period); the law
    then sees the height and its rate as inputs instead of repeating their expressions in each
    of its own. With a ``sample_period``, a :class:`ToolTipSampler` (Python, once
    a period) samples the tool tip's position p_s and translational Jacobian J at q_s, and each
    integrator stage runs, in C++ only, ``[p; v] = [p_s + J (q - q_s); J v]`` (a
    ``LinearTransformDensity``, Drake's matrix-times-vector with the matrix an input), the law on
    them, and the generalized force ``J_z^T f``: exact at the samples, the position's error second
    order and the Jacobian's first order in the joints' motion within the period (about 1e-8 m and
    1e-4 relative at 0.1 rad/s over 1 ms). The stand-in robot runs that on arms with more than three
    joints, so that no Python runs at an integrator stage; ``simulate`` keeps the exact Python
    contact there.

    Input ports:   arm_state [q; v] (rad, rad/s), surface_state [z_s; z_s'] (m, m/s)
    Output ports:  contact_force f (N, >= 0), generalized_contact_force J^T F_Eo_W (N m),
                   tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s), deformation (m)
    State:         continuous, the model's state; for a stateless law (elastic,
                   Kelvin-Voigt, Hunt-Crossley) one constant placeholder: a symbolic system
                   without state aborts in a diagram with continuous state (pydrake 1.51).
                   Without a ``sample_period``, then one constant placeholder for each of the
                   two kinematics systems; with one, the sampler's discrete state.

    Args:
        plant: the finalized arm plant (float), with three velocities unless
            ``sample_period`` is given.
        model: the simulated tissue model (see :func:`supports_symbolic_contact`).
        sample_period: the kinematics' sample period, s (None: exact, as expressions).
    """

    def __init__(
        self, plant: MultibodyPlant, model: TissueModel, sample_period: float | None = None
    ) -> None:
        super().__init__()
        if not supports_symbolic_contact(model):
            raise InvalidParameterError("model", model.name, "a model without a discrete history")
        if sample_period is None and plant.num_velocities() != 3:
            raise InvalidParameterError(
                "arm joints",
                plant.num_velocities(),
                "3 for the exact symbolic kinematics (more with a sample_period)",
            )
        self.model = model
        if sample_period is not None:
            self._build_sampled(plant, model, sample_period)
            return
        self._build_exact(plant, model)

    def _build_exact(self, plant: MultibodyPlant, model: TissueModel) -> None:
        """The contact on the plant's kinematics as expressions (see the class)."""
        n = plant.num_velocities()
        arm_state = MakeVectorVariable(plant.num_multibody_states(), "x")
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
        builder = DiagramBuilder()
        add, connect = builder.AddNamedSystem, builder.Connect
        # Added first: the model's state leads the Diagram's continuous state.
        tip_along_z = MakeVectorVariable(2, "e")  # [z; z'] of the tool tip
        law = add(
            "symbolic_contact_law",
            _law_system(model, tip_along_z, tip_along_z[0], tip_along_z[1]),
        )
        along_z = add(
            "tool_tip_along_z",
            _kinematics_system(arm_state, [p_WoEo_W[2], v_WEo_W[2], *jacobian[2]], "k"),
        )
        tip = add("tool_tip", _kinematics_system(arm_state, [*p_WoEo_W, *v_WEo_W], "h"))
        parts = add("tool_tip_along_z_parts", Demultiplexer([2, n]))
        connect(along_z.get_output_port(), parts.get_input_port())
        inputs = add("contact_inputs", Multiplexer([2, 2]))
        connect(parts.get_output_port(0), inputs.get_input_port(0))
        connect(inputs.get_output_port(), law.get_input_port())
        builder.ExportInput(along_z.get_input_port(), "arm_state")
        builder.ConnectInput("arm_state", tip.get_input_port())
        builder.ExportInput(inputs.get_input_port(1), "surface_state")
        _export_contact(builder, law, parts.get_output_port(1), tip.get_output_port(), n)
        builder.BuildInto(self)
        self.set_name("tissue_contact")

    def _build_sampled(self, plant: MultibodyPlant, model: TissueModel, period: float) -> None:
        """The contact on the kinematics sampled every ``period`` s (see the class)."""
        n = plant.num_velocities()
        tip_state = MakeVectorVariable(6, "e")  # [p_WoEo_W; v_WEo_W]
        builder = DiagramBuilder()
        add, connect = builder.AddNamedSystem, builder.Connect
        sampler = add("tool_tip_sampler", ToolTipSampler(plant, period))
        maps = add("tool_tip_maps", Demultiplexer(sampler.blocks))
        connect(sampler.get_output_port(), maps.get_input_port())
        # The distribution is unused: only w_out = A w_in + b is evaluated.
        tip = add("tool_tip", LinearTransformDensity(RandomDistribution.kGaussian, 2 * n, 6))
        connect(maps.get_output_port(0), tip.get_input_port_A())
        connect(maps.get_output_port(1), tip.get_input_port_b())
        inputs = add("contact_inputs", Multiplexer([6, 2]))
        connect(tip.get_output_port_w_out(), inputs.get_input_port(0))
        law = add("symbolic_contact_law", _law_system(model, tip_state, tip_state[2], tip_state[5]))
        connect(inputs.get_output_port(), law.get_input_port())
        builder.ExportInput(tip.get_input_port_w_in(), "arm_state")
        builder.ConnectInput("arm_state", sampler.get_input_port())
        builder.ExportInput(inputs.get_input_port(1), "surface_state")
        _export_contact(builder, law, maps.get_output_port(2), tip.get_output_port_w_out(), n)
        builder.BuildInto(self)
        self.set_name("tissue_contact")

    def initial_state(self, deformation: float = 0.0) -> np.ndarray:
        """The continuous state at rest under a held ``deformation`` (m): the tissue's (a
        stateless law's placeholder: 0), then the kinematics systems' placeholders (0)."""
        tissue = self.model.rest_state(deformation) or [0.0]
        placeholders = self.num_continuous_states() - len(tissue)
        return np.asarray([*tissue, *[0.0] * placeholders], dtype=float)

"""One control sample of ``drake-aob run``, composed of the kernels in the order of a Drake
update of the composed controller half: link watchdog -> safety supervisor -> AOB ->
surface-motion feed-forward -> operational-space law -> the command less the driver's
gravity. Every system's update reads the states of the sample before (and the inputs at the
sample); the command leaves after the updates.

The systems' states lie side by side in one float64 vector, at the offsets of ``layout``
(int64, :data:`LAYOUT_SIZE` entries): the starts of the watchdog's, the supervisor's, the
AOB's (``[x_hat_a; u; beta]``), the feed-forward's (none without one) and the law's held
state, and the end. Parameters: each system's vector (:mod:`~drake_aob.kernels.safety`,
:mod:`~drake_aob.kernels.aob`, :mod:`~drake_aob.kernels.feedforward` (size 0: no
feed-forward), :mod:`~drake_aob.kernels.operational_space`), the watchdog's ``stale_after``
(s).

The arm's terms at the sample's arm state come in as arrays (see
:mod:`~drake_aob.kernels.operational_space`): a 3 x n translational Jacobian (and bias) runs
the 3-DOF law, a 6 x n spatial one the redundant law (surface normal: world z); ``R_WE`` is
read by the redundant law only; ``tau_g`` (gravity's generalized force) is what the driver's
gravity compensation adds back. :func:`arm_control_sample` computes them itself, with the
arm kernel (:func:`~drake_aob.kernels.arm.spatial_terms`), so that a whole cycle of ``run``,
from the arm state and the readings to the command, is one compiled call.

The controllers' updates themselves are :func:`controllers_sample`, which ``run``'s
:func:`control_sample` (behind the link watchdog, the tool tip from the arm's terms) and
``simulate``'s :func:`station_sample` (the sensor's force and the plant's tool tip, the
stiffness estimator too, the station's outputs after) both call: one statement of a sample.
"""

from __future__ import annotations

import numpy as np

from drake_aob.kernels.aob import (
    NUM_AUGMENTED,
    NUM_PLANT,
    active_state,
    aob_step,
    force_prediction,
    resting_estimate,
)
from drake_aob.kernels.arm import spatial_terms
from drake_aob.kernels.feedforward import FEEDFORWARD, SURFACE, feedforward_sample
from drake_aob.kernels.jit import kernel
from drake_aob.kernels.linalg import matvec
from drake_aob.kernels.operational_space import (
    driver_command,
    held_position_law,
    held_redundant_law,
    held_torque,
)
from drake_aob.kernels.periodic import periodic_step
from drake_aob.kernels.safety import (
    ENGAGED,
    FAULT,
    HOLD,
    MODE,
    PENETRATION_RATE,
    axis_command,
    supervise,
)
from drake_aob.kernels.stiffness import BETA, VARIANCE, stiffness_step
from drake_aob.kernels.stiffness import NUM_PARAMETERS as NUM_ESTIMATOR_PARAMETERS
from drake_aob.kernels.watchdog import passed_force, watchdog_step

#: ``layout``'s entries: where each system's state starts, and the end.
WATCHDOG, SUPERVISOR, AOB, FEEDFORWARD_STATE, LAW, END = range(6)
LAYOUT_SIZE = 6
#: A station sample's ``layout`` (:func:`station_sample`) adds the end of the stiffness
#: estimator's state, which follows the law's (empty without an estimator).
ESTIMATOR_END = 6
STATION_LAYOUT_SIZE = 7


@kernel
def controller_command(
    supervisor_parameters, aob_parameters, feedforward_parameters, layout, state
):
    """``(axis command, controller's command, feed-forward)`` (m/s^2) of the systems'
    ``state``: the controller's command is the AOB's control plus the feed-forward, the axis
    command what the supervisor passes to the law for it in its mode."""
    aob = state[layout[AOB] : layout[FEEDFORWARD_STATE]]
    supervisor = state[layout[SUPERVISOR] : layout[AOB]]
    feedforward = 0.0
    if feedforward_parameters.shape[0] > 0:
        feedforward = state[layout[FEEDFORWARD_STATE] + FEEDFORWARD]
    controller = aob[int(aob_parameters[NUM_AUGMENTED])] + feedforward
    axis = axis_command(
        supervisor_parameters, int(supervisor[MODE]), controller, supervisor[PENETRATION_RATE]
    )
    return axis, controller, feedforward


@kernel
def command_torque(
    supervisor_parameters, aob_parameters, feedforward_parameters, layout, state, tau_g, command
):
    """The command of the systems' ``state`` into ``command`` (N m): the law's held torque
    for the supervisor's axis command, less the driver's gravity compensation (``tau_g`` at
    the sample's arm state)."""
    axis, _, _ = controller_command(
        supervisor_parameters, aob_parameters, feedforward_parameters, layout, state
    )
    law = state[layout[LAW] : layout[END]]
    driver_command(law, command.shape[0], axis, tau_g, command)


@kernel
def controllers_sample(
    supervisor_parameters,
    aob_parameters,
    periodic,
    step_parameters,
    rates,
    feedforward_parameters,
    estimator_parameters,
    law_parameters,
    layout,
    state,
    estimator,
    now,
    arm_state,
    measured,
    tool_tip,
    desired_force,
    R_WE,
    p_WoEo_W,
    J,
    Jdot_v,
    M,
    tau_bias,
    new_state,
    new_estimator,
):
    """The controllers' updates of one sample at ``now`` (s): the supervisor's, the AOB's,
    the feed-forward's (none without), the stiffness estimator's (none: size-0
    ``estimator_parameters``) and the law's, each from the states before the sample and the
    inputs at it, into ``new_state`` (the estimator's, apart, into ``new_estimator``).
    Inputs: the arm state ``[q; v]``, the force the supervisor reads (N), the tool tip
    ``[p_WoEo_W; v_WEo_W]`` (m, m/s) the supervisor, the feed-forward and the estimator read,
    the desired force (N), the arm's terms at the arm state. ``estimator_parameters``: the
    estimator kernel's (:mod:`~drake_aob.kernels.stiffness`) followed by the tool tip's
    height at first contact (m), from which the deformation is measured. A periodic AOB
    (``periodic``: the periodic kernels' parameters, :mod:`~drake_aob.kernels.periodic`;
    size 0: the AOB is not periodic) steps with ``step_parameters`` (the AOB kernels' of
    the design whose Kalman gain is in use) at ``rates``
    (:func:`~drake_aob.kernels.periodic.periodic_step`'s); its force prediction and its rest
    are of ``aob_parameters`` (the design of the tissue in use), as are the plain AOB's step.

    Returns ``(held, safe, applied, in_contact)``: False where the law's terms are singular
    (``new_state`` then undefined), the safe force (N) every controller read, the control the
    AOB predicted with (m/s^2: what the axis applied less the feed-forward), whether the
    supervisor kept the AOB in contact.
    """
    n = M.shape[0]
    q, v = arm_state[:n], arm_state[n:]
    supervisor = state[layout[SUPERVISOR] : layout[AOB]]
    aob = state[layout[AOB] : layout[FEEDFORWARD_STATE]]
    feedforward = state[layout[FEEDFORWARD_STATE] : layout[LAW]]
    law = state[layout[LAW] : layout[END]]
    new_supervisor = new_state[layout[SUPERVISOR] : layout[AOB]]
    new_aob = new_state[layout[AOB] : layout[FEEDFORWARD_STATE]]
    new_feedforward = new_state[layout[FEEDFORWARD_STATE] : layout[LAW]]
    new_law = new_state[layout[LAW] : layout[END]]
    # What the composed systems read from each other's ports: outputs of the states before
    # the sample, inputs at the sample.
    axis, controller, feedforward_before = controller_command(
        supervisor_parameters, aob_parameters, feedforward_parameters, layout, state
    )
    mode = int(supervisor[MODE])
    safe, _ = supervise(
        supervisor_parameters,
        supervisor,
        now,
        measured,
        force_prediction(aob_parameters, aob),
        controller,
        -tool_tip[5],
        new_supervisor,
    )
    held = np.empty(n)
    applied = held_torque(law, n, axis, held) - feedforward_before
    in_contact = mode in (ENGAGED, HOLD)
    if periodic.shape[0] > 0:
        periodic_step(step_parameters, periodic, aob, rates, safe, desired_force, applied, new_aob)
        if not in_contact:
            resting_estimate(aob_parameters, safe, applied, new_aob)
            new_aob[int(aob_parameters[NUM_AUGMENTED])] = applied
    else:
        aob_step(aob_parameters, aob, safe, desired_force, applied, in_contact, new_aob)
    if feedforward_parameters.shape[0] > 0:
        feedforward_sample(feedforward_parameters, feedforward, safe, -tool_tip[2], new_feedforward)
    if estimator_parameters.shape[0] > 0:
        deformation = estimator_parameters[NUM_ESTIMATOR_PARAMETERS] - tool_tip[2]
        stiffness_step(estimator_parameters, estimator, deformation, safe, new_estimator)
    if J.shape[0] == 3:
        held_ok = held_position_law(
            law_parameters, p_WoEo_W, J, Jdot_v, M, tau_bias, v, safe, new_law
        )
    else:
        normal = np.zeros(3)
        normal[2] = 1.0
        held_ok = held_redundant_law(
            law_parameters, R_WE, p_WoEo_W, J, Jdot_v, M, tau_bias, q, v, safe, normal, new_law
        )
    return held_ok, safe, applied, in_contact


@kernel
def control_sample(
    stale_after,
    supervisor_parameters,
    aob_parameters,
    periodic,
    step_parameters,
    rates,
    feedforward_parameters,
    law_parameters,
    layout,
    state,
    now,
    arm_state,
    status_stamp,
    force_reading,
    force_stamp,
    shutdown,
    desired_force,
    R_WE,
    p_WoEo_W,
    J,
    Jdot_v,
    M,
    tau_bias,
    tau_g,
    new_state,
    tool_tip,
    command,
):
    """One sample at ``now`` (s): the systems' states after it into ``new_state``, the tool
    tip ``[p_WoEo_W; v_WEo_W]`` (m, m/s) into ``tool_tip``, the command (N m) into
    ``command``. Inputs: the arm state ``[q; v]`` and the status stamp (s) of the newest
    status, the newest force reading (N) and its stamp (s), ``shutdown`` (nonzero: the
    reading is NaN for good, the supervisor holds and retracts), the desired force (N).
    The link watchdog passes the reading, the tool tip comes from the arm's terms, then
    :func:`controllers_sample` (no estimator; ``periodic`` to ``rates``: a periodic AOB's, as
    there, size 0 for another). Returns False where the law's terms are singular
    (``new_state`` then undefined)."""
    n = M.shape[0]
    watchdog = state[layout[WATCHDOG] : layout[SUPERVISOR]]
    new_watchdog = new_state[layout[WATCHDOG] : layout[SUPERVISOR]]
    # The tool tip at the sample: the translational rows of the Jacobian (the last three).
    rows = J.shape[0]
    v_WEo_W = np.empty(3)
    matvec(J[rows - 3 :], arm_state[n:], v_WEo_W)
    for i in range(3):
        tool_tip[i] = p_WoEo_W[i]
        tool_tip[3 + i] = v_WEo_W[i]
    no_estimator = np.empty(0)
    held_ok, _, _, _ = controllers_sample(
        supervisor_parameters,
        aob_parameters,
        periodic,
        step_parameters,
        rates,
        feedforward_parameters,
        no_estimator,
        law_parameters,
        layout,
        state,
        no_estimator,
        now,
        arm_state,
        passed_force(watchdog, force_reading, shutdown),
        tool_tip,
        desired_force,
        R_WE,
        p_WoEo_W,
        J,
        Jdot_v,
        M,
        tau_bias,
        new_state,
        no_estimator,
    )
    watchdog_step(watchdog, now, status_stamp, force_stamp, stale_after, new_watchdog)
    if not held_ok:
        return False
    # The command that leaves after this sample's updates.
    command_torque(
        supervisor_parameters,
        aob_parameters,
        feedforward_parameters,
        layout,
        new_state,
        tau_g,
        command,
    )
    return True


@kernel
def law_terms(
    topology,
    X_PF,
    axis_F,
    mass,
    p_MoBcm_M,
    I_BBcm_M,
    damping,
    reflected_inertia,
    g_W,
    tool_body,
    X_ME,
    scratch,
    R_WE,
    p_WoEo_W,
    V_WE,
    J_WE,
    Jdot_v,
    M,
    tau_bias,
    tau_g,
    J_translational,
    Jdot_v_translational,
    arm_state,
):
    """The arm kernel's terms at ``arm_state`` into ``R_WE`` to ``tau_g`` (overwritten), and
    ``(J, Jdot_v)`` of the law that the arm runs: the 3-DOF law's translational rows (into
    ``J_translational``, ``Jdot_v_translational``) on 3 joints, the spatial ones otherwise (as
    :func:`~drake_aob.systems.operational_space.operational_space_law` chooses)."""
    n = M.shape[0]
    spatial_terms(
        topology,
        X_PF,
        axis_F,
        mass,
        p_MoBcm_M,
        I_BBcm_M,
        damping,
        reflected_inertia,
        g_W,
        tool_body,
        X_ME,
        scratch,
        arm_state[:n],
        arm_state[n:],
        R_WE,
        p_WoEo_W,
        V_WE,
        J_WE,
        Jdot_v,
        M,
        tau_bias,
        tau_g,
    )
    if n != 3:
        return J_WE, Jdot_v
    # The 3-DOF law's terms: the translational rows (Drake's order: angular first).
    for i in range(3):
        Jdot_v_translational[i] = Jdot_v[3 + i]
        for j in range(n):
            J_translational[i, j] = J_WE[3 + i, j]
    return J_translational, Jdot_v_translational


@kernel
def arm_control_sample(
    stale_after,
    supervisor_parameters,
    aob_parameters,
    periodic,
    step_parameters,
    rates,
    feedforward_parameters,
    law_parameters,
    layout,
    topology,
    X_PF,
    axis_F,
    mass,
    p_MoBcm_M,
    I_BBcm_M,
    damping,
    reflected_inertia,
    g_W,
    tool_body,
    X_ME,
    scratch,
    R_WE,
    p_WoEo_W,
    V_WE,
    J_WE,
    Jdot_v,
    M,
    tau_bias,
    tau_g,
    J_translational,
    Jdot_v_translational,
    state,
    now,
    arm_state,
    status_stamp,
    force_reading,
    force_stamp,
    shutdown,
    desired_force,
    new_state,
    tool_tip,
    command,
):
    """:func:`control_sample` with the arm's terms at ``arm_state`` computed by the arm
    kernel: its parameters (``topology`` to ``scratch``, :attr:`ArmKernel.parameters
    <drake_aob.kernels.arm.ArmKernel.parameters>`), then its outputs (``R_WE`` to ``tau_g``,
    overwritten: the terms at this sample), then a 3 x n and a 3 array for the 3-DOF law's
    translational Jacobian and bias (overwritten on a 3-joint arm, unread otherwise), then
    :func:`control_sample`'s arguments from ``state`` on. The law is the 3-DOF one on 3
    joints, the redundant one otherwise (as
    :func:`~drake_aob.systems.operational_space.operational_space_law` chooses). Returns False
    where the law's terms are singular."""
    J, bias = law_terms(
        topology,
        X_PF,
        axis_F,
        mass,
        p_MoBcm_M,
        I_BBcm_M,
        damping,
        reflected_inertia,
        g_W,
        tool_body,
        X_ME,
        scratch,
        R_WE,
        p_WoEo_W,
        V_WE,
        J_WE,
        Jdot_v,
        M,
        tau_bias,
        tau_g,
        J_translational,
        Jdot_v_translational,
        arm_state,
    )
    return control_sample(
        stale_after,
        supervisor_parameters,
        aob_parameters,
        periodic,
        step_parameters,
        rates,
        feedforward_parameters,
        law_parameters,
        layout,
        state,
        now,
        arm_state,
        status_stamp,
        force_reading,
        force_stamp,
        shutdown,
        desired_force,
        R_WE,
        p_WoEo_W,
        J,
        bias,
        M,
        tau_bias,
        tau_g,
        new_state,
        tool_tip,
        command,
    )


@kernel
def station_outputs(
    supervisor_parameters,
    aob_parameters,
    feedforward_parameters,
    estimator_parameters,
    layout,
    num_joints,
    state,
):
    """What the controller station outputs from its systems' states, the first
    ``layout[ESTIMATOR_END]`` entries of ``state`` (a :data:`STATION_LAYOUT_SIZE` ``layout``),
    into the entries after them: the law's torque (``num_joints``, N m, no gravity removed:
    the simulated arm's actuation), then the signals, in this order: the command the axis
    applied (m/s^2, after the clamp), the AOB's control u (m/s^2) and active state H_d d_hat
    (m/s^2), the supervisor's mode and last fault, the AOB's plant state estimate, then with
    an estimator its beta (N/m) and variance ((N/m)^2), with a feed-forward its u_ff (m/s^2)
    and surface estimate ``[s (m); s' (m/s)]``, with the redundant law its orientation error
    and null-space drift (rad)."""
    axis, _, _ = controller_command(
        supervisor_parameters, aob_parameters, feedforward_parameters, layout, state
    )
    n = num_joints
    law = state[layout[LAW] : layout[END]]
    aob = state[layout[AOB] : layout[FEEDFORWARD_STATE]]
    supervisor = state[layout[SUPERVISOR] : layout[AOB]]
    begin = layout[ESTIMATOR_END]
    torque = state[begin : begin + n]
    signals = state[begin + n :]
    signals[0] = held_torque(law, n, axis, torque)
    signals[1] = aob[int(aob_parameters[NUM_AUGMENTED])]
    signals[2] = active_state(aob_parameters, aob)
    signals[3] = supervisor[MODE]
    signals[4] = supervisor[FAULT]
    k = 5
    for i in range(int(aob_parameters[NUM_PLANT])):
        signals[k] = aob[i]
        k += 1
    if estimator_parameters.shape[0] > 0:
        estimator = state[layout[END] : layout[ESTIMATOR_END]]
        signals[k] = estimator[BETA]
        signals[k + 1] = estimator[VARIANCE]
        k += 2
    if feedforward_parameters.shape[0] > 0:
        feedforward = state[layout[FEEDFORWARD_STATE] : layout[LAW]]
        signals[k] = feedforward[FEEDFORWARD]
        signals[k + 1] = feedforward[SURFACE]
        signals[k + 2] = feedforward[SURFACE + 1]
        k += 3
    if law.shape[0] == 2 * n + 4:
        signals[k] = law[2 * n + 2]
        signals[k + 1] = law[2 * n + 3]


@kernel
def station_sample(
    supervisor_parameters,
    aob_parameters,
    periodic,
    step_parameters,
    rates,
    feedforward_parameters,
    estimator_parameters,
    law_parameters,
    layout,
    topology,
    X_PF,
    axis_F,
    mass,
    p_MoBcm_M,
    I_BBcm_M,
    damping,
    reflected_inertia,
    g_W,
    tool_body,
    X_ME,
    scratch,
    R_WE,
    p_WoEo_W,
    V_WE,
    J_WE,
    Jdot_v,
    M,
    tau_bias,
    tau_g,
    J_translational,
    Jdot_v_translational,
    state,
    now,
    inputs,
    new_state,
):
    """One sample of ``simulate``'s controller station at ``now`` (s): the arm's terms by the
    arm kernel (:func:`law_terms`, its arguments from ``topology`` to
    ``Jdot_v_translational``), :func:`controllers_sample` (``periodic`` to ``rates``: its
    periodic AOB's; size 0 for another), then :func:`station_outputs` of the
    states after it, into ``new_state``. ``inputs``: ``[q; v]`` (rad, rad/s), the force the
    sensor measured (N), the tool tip ``[p_WoEo_W; v_WEo_W]`` (m, m/s) the plant gives, the
    desired force (N). ``state`` and ``new_state``: the systems' states at a
    :data:`STATION_LAYOUT_SIZE` ``layout`` (no watchdog: its slice is empty; the stiffness
    estimator's state, when there is one, after the law's), then the outputs
    (:func:`station_outputs`). Returns :func:`controllers_sample`'s ``(held, safe, applied,
    in_contact)``; the outputs are undefined where not ``held``."""
    n = M.shape[0]
    arm_state = inputs[: 2 * n]
    J, bias = law_terms(
        topology,
        X_PF,
        axis_F,
        mass,
        p_MoBcm_M,
        I_BBcm_M,
        damping,
        reflected_inertia,
        g_W,
        tool_body,
        X_ME,
        scratch,
        R_WE,
        p_WoEo_W,
        V_WE,
        J_WE,
        Jdot_v,
        M,
        tau_bias,
        tau_g,
        J_translational,
        Jdot_v_translational,
        arm_state,
    )
    result = controllers_sample(
        supervisor_parameters,
        aob_parameters,
        periodic,
        step_parameters,
        rates,
        feedforward_parameters,
        estimator_parameters,
        law_parameters,
        layout,
        state,
        state[layout[END] : layout[ESTIMATOR_END]],
        now,
        arm_state,
        inputs[2 * n],
        inputs[2 * n + 1 : 2 * n + 7],
        inputs[2 * n + 7],
        R_WE,
        p_WoEo_W,
        J,
        bias,
        M,
        tau_bias,
        new_state,
        new_state[layout[END] : layout[ESTIMATOR_END]],
    )
    if result[0]:
        station_outputs(
            supervisor_parameters,
            aob_parameters,
            feedforward_parameters,
            estimator_parameters,
            layout,
            n,
            new_state,
        )
    return result

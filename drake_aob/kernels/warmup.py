"""Compile every controller kernel once, with the argument types the systems pass, before a
loop needs them: a cold compile takes tens of seconds, a load from the disk cache a fraction
of one (``benchmarks/bench_kernels.py`` prints both).

The values below only carry the types (float64 C-ordered arrays, float64 and int64 scalars,
booleans); numba compiles one machine code per combination of types, which is what the cache
keeps.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drake_aob.kernels import (
    aob,
    arm,
    feedforward,
    linalg,
    operational_space,
    periodic,
    safety,
    sample,
    stiffness,
    watchdog,
)


def _vector(size: int) -> np.ndarray:
    return np.zeros(size)


def _aob_parameters(n: int = 4, plant: int = 3) -> np.ndarray:
    parameters = np.zeros(aob.parameter_size(n, plant))
    parameters[aob.NUM_AUGMENTED], parameters[aob.NUM_PLANT] = n, plant
    return parameters


def _law_parameters(n: int) -> np.ndarray:
    parameters = np.zeros(operational_space.parameter_size(n))
    parameters[operational_space.NUM_JOINTS] = n
    parameters[operational_space.ROLL_REFERENCE] = 1.0
    return parameters


def _spd(n: int) -> np.ndarray:
    return np.eye(n)


def _calls() -> list[tuple[str, object, tuple]]:
    """Each kernel with arguments of the types its callers pass."""
    T = 1e-3
    n, nv = 7, 3
    aob_parameters = _aob_parameters()
    aob_state = _vector(6)
    supervisor_parameters = np.ones(safety.NUM_PARAMETERS)
    supervisor_state = _vector(safety.NUM_STATES)
    feedforward_parameters = np.ones(feedforward.NUM_PARAMETERS)
    feedforward_state = _vector(feedforward.NUM_STATES)
    law3, law7 = _law_parameters(nv), _law_parameters(n)
    J3, J6 = np.eye(3), np.hstack([np.eye(6), np.zeros((6, 1))])
    rotation, point = np.eye(3), _vector(3)
    layout = np.array([0, 8, 20, 26, 33, 33 + 2 * n + 4])
    state = _vector(layout[-1])
    terms7 = (rotation, point, J6, _vector(6), _spd(n), _vector(n), _vector(n))
    # A chain: each body's parent the one before (a body its own parent would loop for ever).
    chain = np.array([[body - 1, arm.REVOLUTE, body] for body in range(n)], dtype=np.int64)
    arm_parameters = (
        chain,
        np.zeros((n, 3, 4)),
        np.zeros((n, 3)),
        _vector(n),
        np.zeros((n, 3)),
        np.zeros((n, 3, 3)),
        _vector(n),
        _vector(n),
        _vector(3),
        np.int64(0),
        np.zeros((3, 4)),
        np.zeros((n + 1, arm.SCRATCH_COLUMNS)),
    )
    arm_terms = (rotation, point, _vector(6), np.zeros((6, n)), _vector(6), _spd(n), _vector(n))
    estimator_parameters = np.ones(stiffness.NUM_PARAMETERS + 1)  # and the contact height
    estimator_state = _vector(stiffness.NUM_STATES)
    station_layout = np.array([*layout[:-1], layout[-1], layout[-1] + stiffness.NUM_STATES])
    station_state = _vector(station_layout[-1] + n + 16)
    # A periodic AOB of one oscillator (n 6: the plant's 3, the walk, the oscillator's 2).
    periodic_parameters = np.zeros(periodic.parameter_size(1))
    periodic_parameters[periodic.FIRST_OSCILLATOR] = 4
    periodic_parameters[periodic.NUM_OSCILLATORS] = 1
    periodic_aob = _aob_parameters(6)
    periodic_state = _vector(6 + 2 + periodic.NUM_RETUNE_STATES)
    rates = _vector(periodic.NUM_RATES + periodic.NUM_RETUNED)
    no_periodic = _vector(0)
    return [
        ("watchdog_step", watchdog.watchdog_step, (_vector(8), T, T, T, 5e-3, _vector(8))),
        ("passed_force", watchdog.passed_force, (_vector(8), 1.0, 0.0)),
        (
            "safe_force",
            safety.safe_force,
            (supervisor_parameters, supervisor_state, T, 1.0, math.nan),
        ),
        ("axis_command", safety.axis_command, (supervisor_parameters, 0, 0.0, 0.0)),
        (
            "supervise",
            safety.supervise,
            (supervisor_parameters, supervisor_state, T, 1.0, 1.0, 0.0, 0.0, _vector(12)),
        ),
        (
            "aob_observe",
            aob.aob_observe,
            (
                np.eye(4),
                *(_vector(4) for _ in range(4)),
                1.0,
                _vector(4),
                0.0,
                1.0,
                2.0,
                _vector(4),
            ),
        ),
        (
            "aob_step",
            aob.aob_step,
            (aob_parameters, aob_state, 1.0, 2.0, math.nan, True, _vector(6)),
        ),
        (
            "retune_decision",
            periodic.retune_decision,
            (periodic_parameters, periodic_state, T, rates, rates[periodic.NUM_RATES :]),
        ),
        (
            "periodic_step",
            periodic.periodic_step,
            (
                periodic_aob,
                periodic_parameters,
                periodic_state,
                rates,
                1.0,
                2.0,
                math.nan,
                _vector(periodic_state.size),
            ),
        ),
        (
            "carry_oscillators",
            periodic.carry_oscillators,
            (periodic_parameters, _vector(6), rates, rates),
        ),
        (
            "turned_transition",
            periodic.turned_transition,
            (periodic_parameters, np.eye(6), rates, np.eye(6)),
        ),
        ("predicted_with", aob.predicted_with, (0.0, math.nan)),
        ("resting_estimate", aob.resting_estimate, (aob_parameters, 1.0, 0.0, _vector(6))),
        ("force_prediction", aob.force_prediction, (aob_parameters, aob_state)),
        ("active_state", aob.active_state, (aob_parameters, aob_state)),
        (
            "feedforward_step",
            feedforward.feedforward_step,
            (feedforward_parameters, feedforward_state, 1.0, 0.0, True, _vector(7)),
        ),
        ("in_contact", feedforward.in_contact, (feedforward_parameters, False, 1.0)),
        (
            "feedforward_sample",
            feedforward.feedforward_sample,
            (feedforward_parameters, feedforward_state, 1.0, 0.0, _vector(7)),
        ),
        (
            "stiffness_step",
            stiffness.stiffness_step,
            (estimator_parameters, estimator_state, 0.0, 1.0, _vector(stiffness.NUM_STATES)),
        ),
        ("matvec", linalg.matvec, (J3, point, _vector(3))),
        (
            "position_law",
            operational_space.position_law,
            (law3, point, J3, point, _spd(nv), point, point, 1.0, *(_vector(nv) for _ in "0123")),
        ),
        (
            "held_position_law",
            operational_space.held_position_law,
            (law3, point, J3, point, _spd(nv), point, point, 1.0, _vector(2 * nv + 2)),
        ),
        (
            "redundant_law",
            operational_space.redundant_law,
            (
                law7,
                *terms7[:6],
                _vector(n),
                _vector(n),
                1.0,
                np.array([0.0, 0.0, 1.0]),
                *(_vector(n) for _ in "0123"),
                _vector(2),
            ),
        ),
        (
            "held_redundant_law",
            operational_space.held_redundant_law,
            (
                law7,
                *terms7[:6],
                _vector(n),
                _vector(n),
                1.0,
                np.array([0.0, 0.0, 1.0]),
                _vector(2 * n + 4),
            ),
        ),
        (
            "command_bounds",
            operational_space.command_bounds,
            (law7, *(_vector(n) for _ in "01234"), True),
        ),
        ("held_torque", operational_space.held_torque, (_vector(2 * n + 4), n, 0.0, _vector(n))),
        (
            "without_driver_gravity",
            operational_space.without_driver_gravity,
            (_vector(n), _vector(n), _vector(n)),
        ),
        (
            "command_torque",
            sample.command_torque,
            (
                supervisor_parameters,
                aob_parameters,
                feedforward_parameters,
                layout,
                state,
                _vector(n),
                _vector(n),
            ),
        ),
        (
            "control_sample",
            sample.control_sample,
            (
                5e-3,
                supervisor_parameters,
                aob_parameters,
                periodic_parameters,
                aob_parameters,
                rates,
                feedforward_parameters,
                law7,
                layout,
                state,
                T,
                _vector(2 * n),
                T,
                1.0,
                T,
                0.0,
                2.0,
                *terms7,
                _vector(layout[-1]),
                _vector(6),
                _vector(n),
            ),
        ),
        (
            # run's whole cycle: the arm's terms by the arm kernel (a chain of n massless
            # revolute joints: the values only carry the types ArmKernel passes).
            "arm_control_sample",
            sample.arm_control_sample,
            (
                5e-3,
                supervisor_parameters,
                aob_parameters,
                periodic_parameters,
                aob_parameters,
                rates,
                feedforward_parameters,
                law7,
                layout,
                *arm_parameters,
                *arm_terms,
                _vector(n),
                np.zeros((3, n)),
                _vector(3),
                state,
                T,
                _vector(2 * n),
                T,
                1.0,
                T,
                0.0,
                2.0,
                _vector(layout[-1]),
                _vector(6),
                _vector(n),
            ),
        ),
        (
            # simulate's station: the same arm, the stiffness estimator and the outputs.
            "station_sample",
            sample.station_sample,
            (
                supervisor_parameters,
                aob_parameters,
                no_periodic,
                aob_parameters,
                no_periodic,
                feedforward_parameters,
                estimator_parameters,
                law7,
                station_layout,
                *arm_parameters,
                *arm_terms,
                _vector(n),
                np.zeros((3, n)),
                _vector(3),
                station_state,
                T,
                _vector(2 * n + 8),
                _vector(station_state.size),
            ),
        ),
        (
            "station_outputs",
            sample.station_outputs,
            (
                supervisor_parameters,
                aob_parameters,
                feedforward_parameters,
                estimator_parameters,
                station_layout,
                n,
                station_state,
            ),
        ),
    ]


def warm_up() -> dict[str, float]:
    """Compile (or load from the cache) every controller kernel with the types the systems
    pass; the seconds each took, by kernel, and ``"total"``."""
    seconds = {}
    begin = time.perf_counter()
    for name, compiled, arguments in _calls():
        start = time.perf_counter()
        compiled(*arguments)
        seconds[name] = time.perf_counter() - start
    seconds["total"] = time.perf_counter() - begin
    return seconds

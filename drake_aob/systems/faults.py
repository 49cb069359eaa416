"""Injected faults of the force reading and of the measured tool position, as systems on the
sensor's and the tool tip's outputs."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aob.faults import POSITION_FAULTS, SENSOR_FAULTS, FaultSpec
from drake_aob.systems.force_sensor import sensor_noise


class FaultySensor(LeafSystem):
    """The force reading with sensor faults injected (:mod:`drake_aob.faults`).

    ``spike`` adds its magnitude, ``nan`` reads NaN, ``dropout`` repeats the last sample (no
    new one), ``stuck`` reads its value (or the last sample), ``bias-drift`` adds a ramp,
    ``noise-burst`` adds white noise (a pure function of the seed and the sample, as the
    sensor's own). Outside the faults the reading passes unchanged.

    Input ports:   measured_force (N, the sensor's reading)
    Output ports:  measured_force (N, with the faults)
    State:         one discrete group [the last reading output (N)], updated every
                   ``sample_period``

    Args:
        faults: the sensor faults (other kinds are refused).
        sample_period: s.
        seed: of the noise bursts.
    """

    def __init__(self, faults: list[FaultSpec], sample_period: float = 1e-3, seed: int = 0):
        super().__init__()
        wrong = [fault.kind for fault in faults if fault.kind not in SENSOR_FAULTS]
        if wrong:
            raise ValueError(f"not sensor faults: {wrong}")
        self.faults = list(faults)
        self.sample_period = sample_period
        self.seed = seed
        self._input = self.DeclareVectorInputPort("measured_force", 1)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "measured_force",
            1,
            self._calc_measured_force,
            prerequisites_of_calc={
                self.time_ticket(),
                self._input.ticket(),
                self.xd_ticket(),
            },
        )

    def reading(self, time: float, clean: float, last: float) -> float:
        """The faulted reading at ``time`` of a clean one, after ``last``."""
        value = clean
        for fault in self.faults:
            if not fault.active(time):
                continue
            parameters = fault.parameters
            if fault.kind == "spike":
                value += parameters["magnitude"]
            elif fault.kind == "nan":
                value = math.nan
            elif fault.kind == "dropout":
                value = last
            elif fault.kind == "stuck":
                value = last if parameters["value"] is None else parameters["value"]
            elif fault.kind == "bias-drift":
                value += parameters["rate"] * (time - fault.start)
            elif fault.kind == "noise-burst":
                sample = math.floor(time / self.sample_period + 1e-6)
                value += parameters["std"] * sensor_noise(self.seed + 7919, sample)
        return value

    def _calc_measured_force(self, context, output):
        last = context.get_discrete_state_vector().GetAtIndex(0)
        output.SetAtIndex(0, self.reading(context.get_time(), self._input.Eval(context)[0], last))

    def _update(self, context, discrete_state):
        # What was read at this tick, kept for a dropout or a stuck reading that follows.
        last = context.get_discrete_state_vector().GetAtIndex(0)
        value = self.reading(context.get_time(), self._input.Eval(context)[0], last)
        if math.isfinite(value):
            discrete_state.set_value(np.array([value]))


class FaultyToolPosition(LeafSystem):
    """The measured tool position with its faults injected (:mod:`drake_aob.faults`).

    ``tool-position`` adds ``bias`` along z and white noise of ``noise_std`` per axis, held over
    each sample (a pure function of the seed and the sample, as the force sensor's noise), to
    ``p_WoEo_W``; the velocity passes unchanged. Outside the faults the state passes unchanged.
    The arm's own state, which the operational-space law reads, is not touched: the error is
    in the position the controllers are told, not in the robot's servo.

    Input ports:   tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s)
    Output ports:  tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s, with the faults)

    Args:
        faults: the tool-position faults (other kinds are refused).
        sample_period: s.
        seed: of the noise.
    """

    def __init__(self, faults: list[FaultSpec], sample_period: float = 1e-3, seed: int = 0):
        super().__init__()
        wrong = [fault.kind for fault in faults if fault.kind not in POSITION_FAULTS]
        if wrong:
            raise ValueError(f"not tool-position faults: {wrong}")
        self.faults = list(faults)
        self.sample_period = sample_period
        self.seed = seed
        self._input = self.DeclareVectorInputPort("tool_tip_state", 6)
        self.DeclareVectorOutputPort(
            "tool_tip_state",
            6,
            self._calc_tool_tip_state,
            prerequisites_of_calc={self.time_ticket(), self._input.ticket()},
        )

    def position_error(self, time: float) -> np.ndarray:
        """The error added to ``p_WoEo_W`` at ``time``, m."""
        error = np.zeros(3)
        sample = math.floor(time / self.sample_period + 1e-6)
        for number, fault in enumerate(self.faults):
            if not fault.active(time):
                continue
            error[2] += fault.parameters["bias"]
            if fault.parameters["noise_std"]:
                for axis in range(3):
                    stream = self.seed + 104729 + 3 * number + axis
                    error[axis] += fault.parameters["noise_std"] * sensor_noise(stream, sample)
        return error

    def _calc_tool_tip_state(self, context, output):
        state = np.array(self._input.Eval(context), copy=True)
        state[:3] += self.position_error(context.get_time())
        output.SetFromVector(state)

"""Injected faults of the force reading, as a 1 ms system on the sensor's output."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aob.faults import SENSOR_FAULTS, FaultSpec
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

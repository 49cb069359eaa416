"""The cost floor under the simulation benchmark: the C++ arm alone and an empty Python system.

    python benchmarks/bench_framework_floor.py [--duration 5]

Prints the CPU time per 1 ms tick (of this process, in ``AdvanceTo``: the simulation runs on
one thread, so CPU time is its cost whatever else loads the machine) of (a) the
MultibodyPlant arm alone, with zero torque, under each fixed-step integrator the scenarios use,
and (b) a chain of N Python LeafSystems that do nothing but a 1 ms discrete update reading one
input and an output reading the state: what Python systems cost before any work.
"""

from __future__ import annotations

import argparse
import time

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from drake_aob.systems.arm import add_probe_arm, connect_constant_inputs

INTEGRATORS = ("runge_kutta2", "semi_explicit_euler")


class EmptyDiscreteSystem(LeafSystem):
    """A 1 ms update that copies its state, and an output of it: only framework overhead."""

    def __init__(self) -> None:
        super().__init__()
        self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(1e-3, 0.0, self._update)
        self._input = self.DeclareVectorInputPort("input", 1)
        self.DeclareVectorOutputPort(
            "output", 1, self._calc_output, prerequisites_of_calc={self.xd_ticket()}
        )

    def _update(self, context, discrete_state) -> None:
        self._input.Eval(context)
        discrete_state.set_value(context.get_discrete_state_vector().CopyToVector())

    def _calc_output(self, context, output) -> None:
        output.SetAtIndex(0, context.get_discrete_state_vector().GetAtIndex(0))


def per_tick(simulator: Simulator, duration: float) -> float:
    """Microseconds of CPU time per simulated millisecond."""
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return (time.process_time() - start) / (duration * 1e3) * 1e6


def arm_alone(integrator: str, duration: float) -> float:
    builder = DiagramBuilder()
    connect_constant_inputs(builder, add_probe_arm(builder))
    simulator = Simulator(builder.Build())
    config = SimulatorConfig(
        integration_scheme=integrator, max_step_size=1e-3, use_error_control=False
    )
    ApplySimulatorConfig(config, simulator)
    return per_tick(simulator, duration)


def empty_chain(count: int, duration: float) -> float:
    builder = DiagramBuilder()
    previous = builder.AddSystem(ConstantVectorSource([1.0])).get_output_port()
    for _ in range(count):
        system = builder.AddSystem(EmptyDiscreteSystem())
        builder.Connect(previous, system.get_input_port())
        previous = system.get_output_port()
    return per_tick(Simulator(builder.Build()), duration)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    args = parser.parse_args()
    print(f"cost floor, {args.duration:g} s simulated, CPU time per 1 ms tick:")
    for integrator in INTEGRATORS:
        cost = arm_alone(integrator, args.duration)
        print(f"  arm alone (C++ MultibodyPlant), {integrator:21s} {cost:7.1f} us")
    for count in (1, 7):
        cost = empty_chain(count, args.duration)
        print(f"  {count} empty Python discrete system(s) {'':19s} {cost:7.1f} us")


if __name__ == "__main__":
    main()

"""Real-time figures of the hardware path: ``drake-aob sim-robot`` and ``drake-aob run`` as two
processes over UDP multicast, inside a private network namespace (no traffic on the machine's
interfaces).

    python benchmarks/bench_hardware.py [--robot probe_arm iiwa14 panda] [--duration 30]
        [--priority normal fifo]

Each pair runs in ``unshare -n`` (loopback only, ``ip route add 224.0.0.0/4 dev lo``: LCM
multicast needs the route): the stand-in robot, then the controller for ``--duration`` s of
force control on the breathing scenario. Prints the controller's timing report (cycles,
missed periods above 2 ms and their share, compute time per cycle, status-to-command latency)
and the stand-in's (its own cycles and the compensation ratio it measured), for each robot at
each priority: ``fifo`` runs both processes under ``chrt -f 50`` (SCHED_FIFO, where that is
permitted). The machine's load average is printed before and after each pair. Targets on a
2-core machine: compute p99 <= 300 us, missed periods <= 1 % (<= 0.1 % under SCHED_FIFO),
latency median <= 1.5 ms.
Figures measured while other work loads the machine are pessimistic.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

URL = "udpm://239.255.76.67:7667?ttl=0"


def run_pair(robot: str, duration: float, fifo: bool) -> tuple[dict, dict]:
    """The stand-in and the controller of ``robot`` for ``duration`` s: their JSON reports."""
    folder = Path(tempfile.mkdtemp(prefix="bench_hardware_"))
    prefix = "chrt -f 50 " if fifo else ""
    command = f"{prefix}{shlex.quote(sys.executable)} -m drake_aob.cli.main"
    robot = shlex.quote(robot)
    script = (
        "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
        f"{command} sim-robot --robot {robot} --lcm '{URL}' --json > {folder}/sim.json & "
        f"{command} run --robot {robot} --lcm '{URL}' --duration {duration} --json "
        f"--status-timeout 120 > {folder}/run.json; wait"
    )
    done = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"failed ({done.returncode}): {done.stderr.strip()}")
    return (
        json.loads((folder / "run.json").read_text()),
        json.loads((folder / "sim.json").read_text()),
    )


def report(robot: str, duration: float, priority: str, run: dict, sim: dict) -> None:
    share = 100.0 * run["missed_periods"] / max(1, run["cycles"])
    print(f"robot {robot}, {duration:g} s, {priority}")
    print(f"  controller: {run['cycles']} cycles, {run['missed_periods']} missed ({share:.2f} %)")
    print(
        f"    compute us median/p99/max: {run['compute_us_median']:.0f} / "
        f"{run['compute_us_p99']:.0f} / {run['compute_us_max']:.0f}"
    )
    print(
        f"    latency ms median/p99/max: {run['latency_ms_median']:.2f} / "
        f"{run['latency_ms_p99']:.2f} / {run['latency_ms_max']:.2f}"
    )
    print(f"    statuses answered {run['statuses_answered']}, stale events {run['stale_events']}")
    sim_share = 100.0 * sim["missed_periods"] / max(1, sim["cycles"])
    print(f"  stand-in: {sim['cycles']} cycles, {sim['missed_periods']} missed ({sim_share:.2f} %)")
    ratio = sim.get("compensation_ratio")
    shown = "-" if ratio is None else f"{100 * ratio:.1f} %"
    print(f"    compensation ratio {shown}, max force {sim['max_force_N']} N", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", nargs="+", default=["probe_arm", "iiwa14", "panda"])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument(
        "--priority",
        nargs="+",
        choices=("normal", "fifo"),
        default=["normal", "fifo"],
        help="normal, and/or SCHED_FIFO 50 (chrt -f 50) (default both)",
    )
    arguments = parser.parse_args()
    print(f"load before: {os.getloadavg()[0]:.2f} (1 min average)")
    for robot in arguments.robot:
        for priority in arguments.priority:
            fifo = priority == "fifo"
            try:
                run, sim = run_pair(robot, arguments.duration, fifo)
            except RuntimeError as error:
                print(f"robot {robot}, {priority}: {error}", file=sys.stderr)
                return 1
            shown = "SCHED_FIFO 50" if fifo else "normal priority"
            report(robot, arguments.duration, shown, run, sim)
            print(f"  load after: {os.getloadavg()[0]:.2f} (1 min average)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Real-time figures of the hardware path, the issue's done-when: ``drake-aob sim-robot`` and
``drake-aob run`` as two processes over UDP multicast, inside a private network namespace (no
traffic on the machine's interfaces), against ``drake-aob simulate breathing --arm R``.

    python benchmarks/bench_hardware.py [--robot probe_arm iiwa14 panda] [--duration 10]
        [--priority normal fifo] [--repeat N] [--no-reference] [--stall S]
        [--command-timeout S] [--experiment breathing|heart] [--controller NAME]
        [--heart-rate HZ] [--respiration-rate HZ]

Each pair runs in ``unshare -n`` (loopback only, ``ip route add 224.0.0.0/4 dev lo``: LCM
multicast needs the route), exactly as a user types it: ``drake-aob sim-robot --robot R --lcm
URL --json &`` then ``drake-aob run --robot R --lcm URL --duration S --json`` (``fifo``: both
under ``chrt -f 50``, SCHED_FIFO, where that is permitted). Prints, per robot and priority, the
controller's timing report (cycles, missed periods above 2 ms and their share, compute time per
cycle, status-to-command latency), the stand-in's (its missed periods and compute time per
cycle) and the compensation ratio the stand-in measured, then a table with the compensation
ratio of ``drake-aob simulate breathing --arm R`` (run once per robot, unless
``--no-reference``) and the gap in points (the issue's goal: within 3). The load average
(``uptime``) is printed before and after each pair, and the CPU time the hypervisor took from
this machine during it (``steal`` of ``/proc/stat``: on a virtual machine, stalls that no
process here caused). ``--repeat N`` runs each pair N times (the table has a row per run: one
run is one sample of a noisy machine). Targets on a 2-core machine: compute p99
<= 300 us, missed periods <= 1 % (<= 0.1 % under SCHED_FIFO), latency median <= 1.5 ms.
Figures measured while other work loads the machine are pessimistic.

``--experiment`` (default breathing) goes to both processes and to the reference; the
controller's flags ``--controller``, ``--heart-rate``, ``--respiration-rate`` (a periodic AOB
on known constant rates) to ``run`` and to the reference, ``drake-aob simulate EXPERIMENT --arm
R`` with the same flags.

``--stall S`` stops the controller (SIGSTOP, then SIGCONT) for ``S`` s once it has sent
``--duration`` x 500 commands (about halfway), as a stalled controller process: the stand-in's
report then shows its command timeouts and the largest force (``--command-timeout`` is passed
on to ``sim-robot``: a large one, say 1000 s, keeps applying the last command as a robot never
does).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

URL = "udpm://239.255.76.67:7667?ttl=0"


def run_pair(
    robot: str,
    duration: float,
    fifo: bool,
    stall: float = 0.0,
    command_timeout: float | None = None,
    experiment: str = "breathing",
    controller_flags: tuple[str, ...] = (),
) -> tuple[dict, dict]:
    """The stand-in and the controller of ``robot`` for ``duration`` s: their JSON reports
    (``stall`` s: the controller stopped halfway, see the module's docstring)."""
    folder = Path(tempfile.mkdtemp(prefix="bench_hardware_"))
    prefix = "chrt -f 50 " if fifo else ""
    python = shlex.quote(sys.executable)
    command = f"{prefix}{python} -m drake_aob.cli.main"
    timeout = "" if command_timeout is None else f" --command-timeout {command_timeout}"
    channel = "PANDA_COMMAND" if robot == "panda" else "IIWA_COMMAND"
    robot = shlex.quote(robot)
    watch = (
        f"{python} {shlex.quote(__file__)} --stall-watch {folder}/run.pid {channel} "
        f"{round(duration * 500)} {stall} & "
        if stall > 0.0
        else ""
    )
    script = (
        "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
        f"{command} sim-robot --robot {robot} --lcm '{URL}' --experiment {experiment} "
        f"--json{timeout} > {folder}/sim.json & "
        f"{command} run --robot {robot} --lcm '{URL}' --experiment {experiment} "
        f"{shlex.join(controller_flags)} --duration {duration} --json "
        f"--status-timeout 120 > {folder}/run.json & echo $! > {folder}/run.pid; {watch}wait"
    )
    done = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True)
    # The pair runs in the background of the shell, whose `wait` reports success whatever the
    # processes did: a report missing or unreadable is the failure, shown with their stderr.
    try:
        if done.returncode != 0:
            raise ValueError(f"the namespace's shell exited {done.returncode}")
        return (
            json.loads((folder / "run.json").read_text()),
            json.loads((folder / "sim.json").read_text()),
        )
    except ValueError as error:
        raise RuntimeError(f"the {robot} pair failed ({error}): {done.stderr.strip()}") from None


def stall_watch(pid_file: str, channel: str, commands: int, seconds: float) -> None:
    """Inside the pair's namespace: once ``commands`` commands have passed on ``channel``,
    stop the controller (its process id in ``pid_file``) for ``seconds`` s."""
    from pydrake.lcm import DrakeLcm

    lcm, seen = DrakeLcm(URL), [0]
    lcm.Subscribe(channel, lambda _: seen.__setitem__(0, seen[0] + 1))
    pid = int(Path(pid_file).read_text())
    while seen[0] < commands:
        lcm.HandleSubscriptions(100)
        if not Path(f"/proc/{pid}").exists():
            return  # the controller has ended first
    os.kill(pid, signal.SIGSTOP)
    time.sleep(seconds)
    os.kill(pid, signal.SIGCONT)


def steal_seconds() -> float:
    """CPU time taken by the hypervisor so far, all CPUs, s (0 where not reported)."""
    fields = Path("/proc/stat").read_text().splitlines()[0].split()
    # cpu user nice system idle iowait irq softirq steal ...: in USER_HZ ticks.
    return int(fields[8]) / os.sysconf("SC_CLK_TCK") if len(fields) > 8 else 0.0


def reference_ratio(
    robot: str, experiment: str = "breathing", controller_flags: tuple[str, ...] = ()
) -> float:
    """The compensation ratio of ``drake-aob simulate EXPERIMENT --arm robot`` with the
    controller's flags."""
    command = [sys.executable, "-m", "drake_aob.cli.main", "simulate", experiment]
    done = subprocess.run(
        [*command, "--arm", robot, *controller_flags, "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout)["compensation_ratio"]


def points(ratio: float | None) -> str:
    return "-" if ratio is None else f"{100 * ratio:.1f} %"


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
    print(
        f"    statuses answered {run['statuses_answered']}, stale events {run['stale_events']}, "
        f"longest gap {run['longest_gap_ms']:.0f} ms, "
        f"longest collector pause {run.get('gc_pause_ms_max')} ms"
    )
    sim_share = 100.0 * sim["missed_periods"] / max(1, sim["cycles"])
    print(f"  stand-in: {sim['cycles']} cycles, {sim['missed_periods']} missed ({sim_share:.2f} %)")
    print(
        f"    compute us median/p99/max: {sim['compute_us_median']:.0f} / "
        f"{sim['compute_us_p99']:.0f} / {sim['compute_us_max']:.0f}"
    )
    print(f"    longest collector pause {sim.get('gc_pause_ms_max')} ms")
    first = sim.get("command_timeout_first_s")
    print(
        f"    command timeouts {sim.get('command_timeouts')}"
        + ("" if first is None else f" (the first at {first:.3f} s)")
        + f", tolerance {sim.get('command_timeout_s')} s"
    )
    print(
        f"    compensation ratio {points(sim.get('compensation_ratio'))}, "
        f"max force {sim['max_force_N']} N",
        flush=True,
    )


def table(rows: list[tuple], references: dict[str, float | None]) -> None:
    """The done-when as a markdown table."""
    print()
    print(
        "| robot | priority | missed (run) | compute p99 us | latency median ms "
        "| missed (sim-robot) | sim-robot us median/p99 | stale events | steal ms "
        "| compensation | simulate | gap |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for robot, priority, run, sim, steal in rows:
        ours, theirs = sim.get("compensation_ratio"), references.get(robot)
        gap = "-" if ours is None or theirs is None else f"{100 * (ours - theirs):+.1f} pt"
        print(
            f"| {robot} | {priority} | {100 * run['missed_periods'] / max(1, run['cycles']):.2f} % "
            f"| {run['compute_us_p99']:.0f} | {run['latency_ms_median']:.2f} "
            f"| {100 * sim['missed_periods'] / max(1, sim['cycles']):.2f} % "
            f"| {sim['compute_us_median']:.0f} / {sim['compute_us_p99']:.0f} "
            f"| {run['stale_events']} | {1e3 * steal:.0f} "
            f"| {points(ours)} | {points(theirs)} | {gap} |"
        )
    if not references:
        return
    print()
    for robot, priority in dict.fromkeys((robot, priority) for robot, priority, *_ in rows):
        gaps = [
            100 * (sim["compensation_ratio"] - references[robot])
            for r, p, _, sim, _ in rows
            if (r, p) == (robot, priority) and sim.get("compensation_ratio") is not None
        ]
        within = sum(abs(gap) <= 3.0 for gap in gaps)
        print(f"{robot}, {priority}: within 3 points of simulate in {within} of {len(gaps)} runs")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", nargs="+", default=["probe_arm", "iiwa14", "panda"])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument(
        "--priority",
        nargs="+",
        choices=("normal", "fifo"),
        default=["normal", "fifo"],
        help="normal, and/or SCHED_FIFO 50 (chrt -f 50) (default both)",
    )
    parser.add_argument("--repeat", type=int, default=1, metavar="N", help="runs per pair")
    parser.add_argument(
        "--no-reference", action="store_true", help="skip drake-aob simulate's ratio"
    )
    parser.add_argument(
        "--stall", type=float, default=0.0, metavar="S", help="stop the controller S s halfway"
    )
    parser.add_argument(
        "--command-timeout", type=float, metavar="S", help="sim-robot's --command-timeout"
    )
    parser.add_argument("--experiment", choices=("breathing", "heart"), default="breathing")
    parser.add_argument("--controller", help="run's --controller (and the reference's)")
    parser.add_argument(
        "--heart-rate", metavar="HZ", help="run's --heart-rate (and the reference's)"
    )
    parser.add_argument(
        "--respiration-rate", metavar="HZ", help="run's --respiration-rate (and the reference's)"
    )
    parser.add_argument("--stall-watch", nargs=4, help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    flags = tuple(
        item
        for flag in ("controller", "heart_rate", "respiration_rate")
        if getattr(arguments, flag) is not None
        for item in (f"--{flag.replace('_', '-')}", getattr(arguments, flag))
    )
    if arguments.repeat < 1:
        parser.error(f"--repeat must be at least 1, got {arguments.repeat}")
    if arguments.stall_watch:
        pid_file, channel, commands, seconds = arguments.stall_watch
        stall_watch(pid_file, channel, int(commands), float(seconds))
        return 0
    print(f"load before: {os.getloadavg()[0]:.2f} (1 min average)")
    rows = []
    for robot in arguments.robot:
        for priority in arguments.priority * arguments.repeat:
            fifo = priority == "fifo"
            stolen = steal_seconds()
            try:
                run, sim = run_pair(
                    robot,
                    arguments.duration,
                    fifo,
                    arguments.stall,
                    arguments.command_timeout,
                    arguments.experiment,
                    flags,
                )
            except RuntimeError as error:
                print(f"robot {robot}, {priority}: {error}", file=sys.stderr)
                return 1
            stolen = steal_seconds() - stolen
            shown = "SCHED_FIFO 50" if fifo else "normal"
            report(robot, arguments.duration, shown, run, sim)
            rows.append((robot, shown, run, sim, stolen))
            print(
                f"  load after: {os.getloadavg()[0]:.2f} (1 min average); "
                f"stolen by the hypervisor during the pair: {1e3 * stolen:.0f} ms"
            )
    references = {}
    if not arguments.no_reference:
        for robot in arguments.robot:
            references[robot] = reference_ratio(robot, arguments.experiment, flags)
    table(rows, references)
    print(f"load at the end: {os.getloadavg()[0]:.2f} (1 min average)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Run a closed-loop experiment in Drake: the paper's static, breathing or heart experiment.

Prints the metrics (force errors on the true contact force after the initial approach; the
compensation ratio against the same run with the robot holding its position). The scenario is a
preset, optionally overridden by a YAML file (--scenario) and by the flags below.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from drake_aob.cli.common import (
    MOTION_FILE_HELP,
    add_arm_arguments,
    add_noise_argument,
    add_output_arguments,
    apply_arm_arguments,
    check_arm_arguments,
    figure_path,
    finite_float,
    motion_file,
    progress_bar,
)
from drake_aob.cli.teleop import add_teleop_arguments, check_teleop_flags
from drake_aob.scenarios import sections
from drake_aob.scenarios.controllers import CONTROLLERS, PERIODIC_CONTROLLERS
from drake_aob.scenarios.sections import RATE_SOURCES, SHAPES

#: The named controllers, those that run the periodic AOB (their rates come from --rates,
#: --heart-rate and --respiration-rate) and the periodic AOB's rate sources, from modules that
#: do not import pydrake: parsing the command line does not load Drake.
CONTROLLER_CHOICES = tuple(CONTROLLERS)
PERIODIC = ", ".join(PERIODIC_CONTROLLERS)
RATE_CHOICES = tuple(RATE_SOURCES)

#: The experiments: the paper's three and the tele-operation on the heart's or breathing's slave.
EXPERIMENTS = ("static", "breathing", "heart", "teleop")
#: ``--motion``: the heart's generator, or the tele-operation's slave preset
#: (:data:`drake_aob.scenarios.teleop.TELEOP_MOTIONS`, spelled here: parsing loads no numpy).
HEART_MOTIONS, TELEOP_MOTIONS = ("synthetic", "realistic"), ("heart", "breathing")
MOTION_CHOICES = (*HEART_MOTIONS, *TELEOP_MOTIONS)

#: Where errors are measured from with tracked or blind rates (after the rates are acquired).
ESTIMATED_RATES_METRICS_START = 10.0

PRINTED = [
    ("compensation_ratio", "compensation ratio", "{:.1%}"),
    ("compensation_ratio_rms", "compensation ratio (RMS)", "{:.1%}"),
    ("compensation_ratio_paper_aob", "  ... paper's AOB, same run", "{:.1%}"),
    ("force_error_p2p_N", "force error p2p (controlled)", "{:.4f} N"),
    ("force_error_p2p_N_uncontrolled", "force error p2p (uncontrolled)", "{:.4f} N"),
    ("force_error_rms_N", "force error RMS", "{:.4f} N"),
    ("steady_state_error_N", "mean force error", "{:+.5f} N"),
    ("force_error_p2p_N_measured", "measured-force error p2p", "{:.4f} N"),
    ("max_force_N", "maximum force", "{:.4f} N"),
    ("overshoot_pct", "overshoot", "{:.2f} %"),
    ("beta_estimate_final", "final beta estimate", "{:.2f} N/m"),
    ("safety_limit_violations", "samples above the force limit", "{:d}"),
    ("orientation_error_max_deg", "probe axis off the normal, max", "{:.4f} deg"),
    ("null_space_drift_max_rad", "null-space drift, max", "{:.1e} rad"),
    ("joint_limit_violations", "samples at a joint limit", "{:d}"),
    (
        "joint_limit_margin_rad",
        "distance to a joint limit, min",
        "{:.4f} rad ({joint_limit_margin_joint})",
    ),
    (
        "joint_torque_max_fraction",
        "joint torque / its limit, max",
        "{:.1%} ({joint_torque_max_joint})",
    ),
    ("tangential_force_max_N", "tangential force, max", "{:.4f} N"),
    ("realtime_factor", "real-time factor", "{:.1f}x"),
]

#: Printed only when not zero: the z-axis contact has no friction, and the line would say nothing.
PRINTED_UNLESS_ZERO = ("tangential_force_max_N",)


#: What a recording does after its last sample (drake_aob.motion.MOTION_ENDS), spelled here so
#: that parsing the command line does not import scipy.
MOTION_ENDS = ("loop", "hold", "mirror")


def add_motion_end_argument(parser: argparse.ArgumentParser) -> None:
    """``--motion-end``, shared with ``compare``."""
    parser.add_argument(
        "--motion-end",
        choices=MOTION_ENDS,
        help="after the last sample of --motion-file: loop (default: the record plays from its "
        "first sample, then repeats, each repeat cross-fading over 1 s from the record's end into "
        "its start), hold (the last height, still), or mirror (backwards, then forwards again)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", choices=EXPERIMENTS)
    parser.add_argument(
        "--scenario",
        type=Path,
        metavar="FILE.yaml",
        help="YAML overrides of the preset (see drake_aob/scenarios/scenario.py; teleop: of "
        "its slave)",
    )
    parser.add_argument(
        "--motion-file",
        type=motion_file,
        metavar="FILE.csv|NAME",
        help=f"play back a recorded surface motion ({MOTION_FILE_HELP})",
    )
    parser.add_argument(
        "--motion",
        choices=MOTION_CHOICES,
        help="heart: the synthetic heart (beats that repeat exactly, default) or the realistic "
        "generator (beat-to-beat variability, drawn from --seed); teleop: the slave's preset, "
        "heart (default) or breathing",
    )
    add_motion_end_argument(parser)
    parser.add_argument(
        "--speed",
        type=finite_float,
        metavar="FACTOR",
        help="play --motion-file FACTOR times faster than recorded (rates too; default 1)",
    )
    add_surface_arguments(parser)
    parser.add_argument(
        "--duration",
        type=finite_float,
        metavar="S",
        help="simulated time, s (default: static 10, breathing and heart 20; 30 with --rates "
        "tracked or estimated; teleop 10, 25 on a recording)",
    )
    parser.add_argument(
        "--metrics-start",
        type=finite_float,
        metavar="S",
        help="measure the errors from this time, s (default 5; 3 static and teleop; 10 with "
        "tracked or estimated rates, and teleop on a recording)",
    )
    parser.add_argument(
        "--seed", type=int, help="sensor-noise seed (default 0; also the realistic heart's draw)"
    )
    add_noise_argument(parser)
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_CHOICES,
        help="the paper's AOB, the periodic AOB, the periodic AOB with the surface-motion "
        "feed-forward (tuned for recorded motion), the baselines (the AOB on an elastic model, "
        "PI, impedance), or off (the robot holds its depth)",
    )
    parser.add_argument(
        "--feedforward",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="add the surface-motion feed-forward (force and tool position through the tissue "
        "model) to the AOB's control",
    )
    parser.add_argument(
        "--heart-rate",
        type=finite_float,
        metavar="HZ",
        help=f"{PERIODIC}: a constant known heart rate, Hz (instead of "
        "the "
        "motion's ECG or columns)",
    )
    parser.add_argument(
        "--respiration-rate",
        type=finite_float,
        metavar="HZ",
        help=f"{PERIODIC}: a constant known respiration rate, Hz (the ventilator setting)",
    )
    parser.add_argument(
        "--rates",
        choices=RATE_CHOICES,
        help=f"{PERIODIC}: rates from the ventilator and ECG (known, "
        "default), tracked from the surface motion the controller estimates (no ECG needed), "
        "estimated blind from the force, or the synthetic heart's true instantaneous rate (a "
        "simulation-only bound)",
    )
    parser.add_argument(
        "--heart-harmonics",
        type=int,
        metavar="COUNT",
        help=f"{PERIODIC}: heartbeat harmonics in the model (default 4)",
    )
    parser.add_argument(
        "--respiration-harmonics",
        type=int,
        metavar="COUNT",
        help=f"{PERIODIC}: respiration harmonics in the model (default 2)",
    )
    parser.add_argument(
        "--fault",
        action="append",
        metavar="NAME[:key=value,...]",
        help="inject a fault (repeatable): spike, dropout, nan, stuck, bias-drift, noise-burst, "
        "stiffness-jump, contact-loss, arrhythmia, tool-position (bias and noise_std, m, on the "
        "measured tool position); keys start, duration and the kind's own "
        "(drake_aob/faults.py lists them with their defaults)",
    )
    parser.add_argument(
        "--supervisor",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the safety supervisor between the controller and the arm (default on: force "
        "limit 5 N, hold or retract on a bad reading; --no-supervisor: the paper's bare loop)",
    )
    parser.add_argument(
        "--force-limit",
        type=finite_float,
        metavar="N",
        help="the supervisor's force limit, N (default 5)",
    )
    parser.add_argument(
        "--estimate-beta",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="on-line beta estimation and re-design (default: on for static)",
    )
    parser.add_argument(
        "--estimate-tissue",
        action="store_true",
        help="on-line estimation of alpha, beta and gamma (each while the motion excites it; "
        "beta drives the re-design)",
    )
    add_arm_arguments(parser)
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="visualise in Meshcat (runs in real time; prints the URL)",
    )
    add_output_arguments(parser)
    add_teleop_arguments(parser)


def add_surface_arguments(parser: argparse.ArgumentParser) -> None:
    """The 3-D surface's flags (the scenario's ``surface`` section and ``motion.axes``)."""
    parser.add_argument(
        "--motion-axes",
        metavar="AXES",
        help="the world axes --motion-file moves the surface along, from its x/x_mm, y/y_mm, "
        "z/z_mm columns (default z; xyz: all three)",
    )
    parser.add_argument(
        "--surface",
        choices=tuple(SHAPES),
        help="the tissue surface's shape (default a plane; sphere and cylinder of "
        "--surface-radius)",
    )
    parser.add_argument(
        "--surface-radius",
        type=finite_float,
        metavar="M",
        help="radius of the sphere or cylinder, m (default 0.05)",
    )
    parser.add_argument(
        "--friction",
        type=finite_float,
        metavar="MU",
        help="Coulomb coefficient of the probe on the surface (default 0.1 on a 3-D surface)",
    )
    parser.add_argument(
        "--tilt",
        type=finite_float,
        metavar="DEG",
        help="the surface turns by +-DEG degrees about the world y axis (its normal tilts)",
    )
    parser.add_argument(
        "--tilt-frequency",
        type=finite_float,
        metavar="HZ",
        help="frequency of --tilt, Hz (default 1.2, a tilt per heartbeat)",
    )


def apply_surface_arguments(scenario, option) -> None:
    """The surface flags onto ``scenario`` (``option(name)``: a flag's value or None; their
    values checked by :func:`check_flags`)."""
    from drake_aob.errors import InvalidParameterError

    surface = scenario.surface
    if option("motion_axes") is not None:
        if not isinstance(scenario.motion, sections.Recorded):
            raise InvalidParameterError(
                "--motion-axes", option("motion_axes"), "used with --motion-file"
            )
        scenario.motion.axes = option("motion_axes")
    if option("surface") is not None:
        surface.shape = carried_variant(surface.shape, SHAPES[option("surface")])
    for flag, target, field in (
        ("surface_radius", "shape", "radius"),
        ("friction", None, "friction"),
    ):
        value = option(flag)
        if value is not None:
            section = surface if target is None else getattr(surface, target)
            if not hasattr(section, field):
                raise InvalidParameterError(
                    f"--{flag.replace('_', '-')}", value, "used with --surface sphere or cylinder"
                )
            setattr(section, field, value)
    if option("tilt") is not None:
        surface.tilt.amplitude_deg = option("tilt")
    if option("tilt_frequency") is not None:
        surface.tilt.frequency = option("tilt_frequency")


def carried_variant(current, cls):
    """A section of variant ``cls`` in place of ``current``: ``current`` itself if it is one,
    else a new one with the fields the two share (the flags change one field of a section
    that, before the typed variants, held every kind's fields)."""
    if isinstance(current, cls):
        return current
    names = {item.name for item in dataclasses.fields(cls)}
    return cls(**{name: getattr(current, name) for name in names if hasattr(current, name)})


def check_flags(arguments: argparse.Namespace) -> None:
    """Refuse the flags that are wrong on their own, before the scenario's modules (and
    Drake's) load: each error names the flag typed and, where a unit slip is likely, says so.
    Flags a command lacks count as not given."""
    from drake_aob.errors import InvalidParameterError
    from drake_aob.tissue.surfaces import require_plausible_radius

    def option(name: str):
        return getattr(arguments, name, None)

    duration, metrics_start = option("duration"), option("metrics_start")
    if duration is not None and not duration > 0.0:
        raise InvalidParameterError("--duration", duration, "> 0 s")
    if metrics_start is not None and not metrics_start >= 0.0:
        raise InvalidParameterError("--metrics-start", metrics_start, ">= 0 s")
    if duration is not None and metrics_start is not None and not metrics_start < duration:
        raise InvalidParameterError(
            "--metrics-start", metrics_start, f"< --duration, {duration:g} s"
        )
    if option("noise_std") is not None and option("noise_std") < 0.0:
        raise InvalidParameterError("--noise-std", option("noise_std"), ">= 0 N")
    if option("speed") is not None and not 0.05 <= option("speed") <= 20.0:
        raise InvalidParameterError("--speed", option("speed"), "in [0.05, 20]")
    if option("surface_radius") is not None:
        require_plausible_radius("--surface-radius", option("surface_radius"))
    if option("friction") is not None and option("friction") < 0.0:
        raise InvalidParameterError(
            "--friction", option("friction"), ">= 0 (a Coulomb coefficient)"
        )
    if option("tilt") is not None and not 0.0 <= option("tilt") <= 45.0:
        raise InvalidParameterError("--tilt", option("tilt"), "in [0, 45] degrees")
    if option("tilt_frequency") is not None and not option("tilt_frequency") > 0.0:
        raise InvalidParameterError("--tilt-frequency", option("tilt_frequency"), "> 0 Hz")
    check_arm_arguments(arguments)
    check_teleop_flags(arguments)


def scenario_from_arguments(arguments: argparse.Namespace):
    """The preset with the YAML file and the flags applied (flags a command lacks count as not
    given: ``compare`` shares this)."""

    def option(name: str):
        return getattr(arguments, name, None)

    check_flags(arguments)
    from drake_aob.errors import InvalidParameterError
    from drake_aob.scenarios.controllers import apply_controller
    from drake_aob.scenarios.scenario import load_scenario, preset, validate_scenario

    if arguments.experiment == "teleop":
        from drake_aob.scenarios.teleop import teleop_preset

        if option("motion") not in (None, *TELEOP_MOTIONS):
            raise InvalidParameterError(
                "--motion", option("motion"), f"one of {', '.join(TELEOP_MOTIONS)} with teleop"
            )
        scenario, _ = teleop_preset(option("motion") or "heart")
    else:
        scenario = preset(arguments.experiment)
    if option("scenario") is not None:
        scenario = load_scenario(option("scenario"), defaults=scenario)
    if option("motion") is not None and arguments.experiment != "teleop":
        if (
            arguments.experiment != "heart"
            or option("motion_file") is not None
            or option("motion") not in HEART_MOTIONS
        ):
            raise InvalidParameterError(
                "--motion",
                option("motion"),
                f"{' or '.join(HEART_MOTIONS)} with the heart experiment, without "
                f"--motion-file (teleop: {' or '.join(TELEOP_MOTIONS)})",
            )
        heart = sections.Heart if option("motion") == "synthetic" else sections.RealisticHeart
        scenario.motion = carried_variant(scenario.motion, heart)
    if option("motion_file") is not None:
        scenario.motion = carried_variant(scenario.motion, sections.Recorded)
        scenario.motion.file = str(option("motion_file"))
    for flag, field in (("motion_end", "end"), ("speed", "speed")):
        if option(flag) is not None:
            if not isinstance(scenario.motion, sections.Recorded):
                name = f"--{flag.replace('_', '-')}"
                raise InvalidParameterError(name, option(flag), "used with --motion-file")
            setattr(scenario.motion, field, option(flag))
    apply_surface_arguments(scenario, option)
    if option("duration") is not None:
        if option("metrics_start") is None and not option("duration") > scenario.metrics_start:
            # A short run measures its second half, and says so (the errors' window is part of
            # every figure it prints).
            print(
                f"drake-aob {option('command') or 'simulate'}: --duration {option('duration'):g} "
                f"s ends before the errors' window starts ({scenario.metrics_start:g} s): the "
                f"errors are measured from t = {option('duration') / 2:g} s, the run's second "
                "half (--metrics-start S sets it)",
                file=sys.stderr,
            )
            scenario.metrics_start = option("duration") / 2
        scenario.duration = option("duration")
    if option("seed") is not None:
        scenario.seed = option("seed")
    if option("noise_std") is not None:
        scenario.sensor.noise_std = option("noise_std")
    if option("controller") is not None:
        apply_controller(scenario, option("controller"))
    elif arguments.experiment == "teleop" and option("motion_file") is not None:
        # A recording's slave: the design tuned for recorded motion, over the window the
        # heart experiment measures a recording in.
        from drake_aob.scenarios.teleop import TELEOP_RECORDED_CONTROLLER, TELEOP_RECORDED_WINDOW

        apply_controller(scenario, TELEOP_RECORDED_CONTROLLER)
        if option("duration") is None and option("metrics_start") is None:
            scenario.duration, scenario.metrics_start = TELEOP_RECORDED_WINDOW
    if option("feedforward") is not None:
        scenario.controller.feedforward.enabled = option("feedforward")
    apply_rate_arguments(scenario, option)
    controller = scenario.controller
    if (
        isinstance(controller.law, sections.PeriodicAob)
        and isinstance(controller.rates, sections.TrackedRates | sections.EstimatedRates)
        and option("duration") is None
        and option("metrics_start") is None
        and option("scenario") is None
    ):
        # Tracking and blind estimation first need a heart window and a breath of data (the
        # tracker locks the heart in 6.4-8.2 s): the errors are measured after it, over 20 s.
        scenario.metrics_start = max(scenario.metrics_start, ESTIMATED_RATES_METRICS_START)
        scenario.duration = scenario.metrics_start + 20.0
    if option("metrics_start") is not None:
        if not 0.0 <= option("metrics_start") < scenario.duration:
            raise InvalidParameterError(
                "--metrics-start",
                option("metrics_start"),
                f">= 0 s and < the duration, {scenario.duration:g} s",
            )
        scenario.metrics_start = option("metrics_start")
    if option("fault"):
        from drake_aob.faults import parse_fault

        for text in option("fault"):
            parse_fault(text)  # each spec checked now, naming what is wrong
        scenario.faults = [*scenario.faults, *option("fault")]
    if option("supervisor") is not None:
        scenario.safety.enabled = option("supervisor")
    if option("force_limit") is not None:
        scenario.safety.force_limit = option("force_limit")
    if option("estimate_beta") is not None:
        scenario.estimator.enabled = option("estimate_beta")
    if option("estimate_tissue"):
        scenario.estimator.enabled, scenario.estimator.parameters = True, "all"
    if isinstance(scenario.controller.law, sections.Off):
        scenario.estimator.enabled = False
    apply_arm_arguments(scenario, arguments)
    return validate_scenario(scenario, str(option("scenario") or "scenario"))


def apply_rate_arguments(scenario, option) -> None:
    """The periodic AOB's flags onto ``scenario`` (``option(name)``: a flag's value or None):
    its rate source, then its harmonics and the known rates (for the sources that take them)."""
    from drake_aob.errors import InvalidParameterError
    from drake_aob.scenarios.scenario import require_plausible_rate

    for flag in ("heart_rate", "respiration_rate"):
        if option(flag) is not None:
            require_plausible_rate(f"--{flag.replace('_', '-')}", option(flag))
    controller = scenario.controller
    for flag in (
        "rates",
        "heart_harmonics",
        "respiration_harmonics",
        "heart_rate",
        "respiration_rate",
    ):
        if option(flag) is not None and not isinstance(controller.law, sections.PeriodicAob):
            raise InvalidParameterError(
                f"--{flag.replace('_', '-')}",
                option(flag),
                "used with --controller aob_periodic or aob_feedforward",
            )
    if option("rates") is not None:
        controller.rates = carried_variant(controller.rates, RATE_SOURCES[option("rates")])
    for flag, section in (
        ("heart_harmonics", controller.law),
        ("respiration_harmonics", controller.law),
        ("heart_rate", controller.rates),
        ("respiration_rate", controller.rates),
    ):
        # A known rate goes to the rate sources that take one (tracked and blind rates find
        # their own: the flag has no effect on them).
        if option(flag) is not None and hasattr(section, flag):
            setattr(section, flag, option(flag))


def format_metrics(metrics: dict[str, Any]) -> str:
    from drake_aob.design.safety import describe_change

    controller = metrics["controller"]
    if metrics["controller_built_from"] != controller:
        controller += f" ({metrics['controller_built_from']})"
    lines = [
        f"{metrics['scenario']} experiment, controller {controller}, "
        f"{metrics['duration_s']:g} s simulated, errors after t = "
        f"{metrics['metrics_start_s']:g} s, seed {metrics['seed']}, sensor noise "
        f"{metrics['noise_std_N']:g} N"
        + ("" if metrics.get("arm", "probe_arm") == "probe_arm" else f", arm {metrics['arm']}")
    ]
    for key, label, pattern in PRINTED:
        value = metrics.get(key)
        if value is not None and not (key in PRINTED_UNLESS_ZERO and value == 0.0):
            # A pattern may name other metrics (the joint a figure is of).
            lines.append(f"  {label:<32} {pattern.format(value, **metrics)}")
    if metrics.get("tissue_estimate_final"):
        estimate, spread = metrics["tissue_estimate_final"], metrics["excitation_final"]
        lines.append(
            f"  {'final tissue estimate':<32} alpha {estimate['alpha']:.3f} N s/m, "
            f"beta {estimate['beta']:.2f} N/m, gamma {estimate['gamma']:.4f} s"
        )
        lines.append(
            f"  {'excitation (last window)':<32} relative std alpha {spread['alpha']:.0%}, "
            f"beta {spread['beta']:.0%}, gamma {spread['gamma']:.0%}"
        )
    adaptation = metrics.get("adaptation")
    if adaptation:
        in_use = adaptation["tissue_in_use_final"]
        lines.append(
            f"  {'adaptation':<32} {adaptation['accepted']} changes accepted, "
            f"{adaptation['refused']} estimates refused, {adaptation['withheld']} withheld "
            f"(not consistent or not converged); designed at the end for alpha "
            f"{in_use['alpha']:.3f} N s/m, beta {in_use['beta']:.2f} N/m, gamma "
            f"{in_use['gamma']:.4f} s"
        )
        lines.append(
            f"  {'  worst margins while adapting':<32} PM "
            f"{adaptation['worst_phase_margin_deg']:.1f} deg, GM "
            f"{adaptation['worst_gain_margin']:.2f} (each design over x1/tolerance-x tolerance "
            "of its estimate)"
        )
        if adaptation["last_refusal"]:
            lines.append(f"  {'  last refusal':<32} {adaptation['last_refusal']}")
    for fault in metrics.get("faults", []):
        settings = ", ".join(
            f"{k} {v:g}" for k, v in fault.items() if k != "kind" and v is not None
        )
        lines.append(f"  injected {fault['kind']}: {settings}")
    for event in metrics.get("faults_detected", []):
        change = describe_change(event["mode"], event["fault"])
        lines.append(f"  supervisor at {event['time']:.3f} s: {change}")
    return "\n".join(lines)


def run(arguments: argparse.Namespace) -> int:
    from drake_aob.cli.common import print_json

    if arguments.experiment == "teleop" and arguments.meshcat:
        from drake_aob.errors import InvalidParameterError

        raise InvalidParameterError("--meshcat", "on", "used with static, breathing or heart")
    if arguments.experiment == "teleop":
        from drake_aob.cli.teleop import run_simulate

        return run_simulate(arguments, scenario_from_arguments(arguments))
    plot_path = figure_path(arguments.plot, arguments.overwrite) if arguments.plot else None
    scenario = scenario_from_arguments(arguments)
    # Only now the simulation machinery (seconds to import): bad input has been refused.
    from drake_aob.scenarios.experiment import run_experiment

    meshcat = None
    if arguments.meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
        print(f"Meshcat: {meshcat.web_url()}")
    bar = progress_bar(0, "simulated", quiet=arguments.json, unit="s")
    bar.total = scenario.duration

    def advance(time: float) -> None:
        bar.update(time - bar.n)

    # The reference runs (uncontrolled, paper's AOB) in worker processes beside this one when
    # they are long enough to pay for starting them.
    result = run_experiment(scenario, meshcat=meshcat, parallel=meshcat is None, progress=advance)
    bar.close()
    if arguments.json:
        print_json(result.metrics)
    else:
        print(format_metrics(result.metrics))
    if plot_path is not None:
        from drake_aob.plots.experiments import plot_experiment

        plot_experiment(result, plot_path)
        if not arguments.json:
            print(f"wrote {plot_path}")
    return 0

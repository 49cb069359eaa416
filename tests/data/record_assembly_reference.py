"""Record the logs ``simulate`` produces for every way a closed loop can be assembled.

    python tests/data/record_assembly_reference.py [--full DIR] [--overwrite] [--commit HASH]
    python tests/data/record_assembly_reference.py --add [--again NAME ...] [--commit HASH]

Each case is a command line of ``drake-aob simulate`` (its scenario made by the command line's
own ``scenario_from_arguments``, YAML overrides and CSV recordings written beside it first),
run for 1 s of simulated time: every preset under every named controller, then the variants
the assembly branches on (motions, rate sources, surfaces, estimators, faults, the python and
compiled implementations, the three arms). ``tests/data/assembly_reference.npz`` keeps, for each
case, its command line and files, the names and shapes of its logged signals, and every signal
at its samples on a 0.1 s grid and its last (one array per case: for each signal in name
order, the kept sample times, then its rows at them); ``tests/scenarios/test_assembly_reference.py``
holds the code to them. ``--full DIR`` also writes each case's complete logs there (one npz each),
for a bit-for-bit comparison. ``--add`` records only the cases the file lacks (a named controller
that came later) and adds them, each with the commit it was recorded from, and with
``--again NAME`` records that case again in its place; the others stay.

The reference was recorded from the code before the assembly was split into typed variants
and stations (``--commit`` names it in the file): first from cf91caa, then again from main at
79e311f, whose Panda cases differ by that branch's new Panda posture (every other case is the
same to the bit); the cases of ``aob_feedforward_identified``, a named controller main gained
after, were added (``--add``) from main at 5fb8f95, before it was merged into the stations, and
``estimator/all_heart_periodic`` recorded again there (``--again``): main's compiled kernels
(f73610d) round the AOB's arithmetic otherwise, a 4e-16 N difference in the contact force at
24 ms that the estimation of all three tissue parameters, barely excited in 1 s, grows to
0.028 N (at dbfeeb1, before them, the case is the 79e311f reference to the bit). The five cases
that estimate all three parameters (``estimator/all_*`` and ``*/aob_feedforward_adaptive``) were
recorded again (``--again``) on branch box at 0906a91: the estimator logs two more signals
(``normalised_innovation``, ``estimate_spread``), ``adaptation_status`` one more entry (the
estimates withheld), and the adaptation's gate, on by default, withholds the estimate at the
first decision; with the gate off every signal logged before is the earlier reference's to
1e-9. The same four ill-conditioned cases (``ILL_CONDITIONED`` in the test) were recorded
again on main at 2d6e1de: the exact symbolic contact evaluates the tool tip's height in a
system of its own, so the law subtracts it from the surface's height as a number instead of
summing the expression's terms with it, a rounding difference of about 1e-16 N that the
estimation of all three parameters grows (every other case holds to 1e-9, and the full-length
runs print the same figures to every printed digit).
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REFERENCE = HERE / "assembly_reference.npz"
#: Simulated time of every case, s, and the start of its metrics window (unused by the logs).
DURATION, METRICS_START = 1.0, 0.5
#: The grid the compact reference keeps samples on, s.
GRID = 0.1

PRESETS = ("static", "breathing", "heart")
CONTROLLERS = (
    "aob",
    "aob_tuned",
    "aob_periodic",
    "aob_feedforward",
    "aob_feedforward_robust",
    "aob_feedforward_identified",
    "aob_feedforward_adaptive",
    "aob_elastic",
    "pi",
    "impedance",
    "off",
)


def _rhythm_recording(columns: str) -> str:
    """A 4 s heart recording (z in mm, 100 Hz) with rhythm columns: ``heart_rate,
    respiration_rate`` or ``r_peak,ventilation_phase`` (heart 1.25 Hz, ventilation 0.7 Hz)."""
    time = np.arange(0.0, 4.0, 0.01)
    z_mm = 1.5 * np.sin(2 * np.pi * 1.25 * time) + 2.0 * np.sin(2 * np.pi * 0.7 * time)
    if columns == "heart_rate,respiration_rate":
        extra = [(1.25 + 0.01 * t, 0.7) for t in time]
    else:
        peaks = (np.abs((time * 1.25) % 1.0) < 1e-9).astype(float)
        extra = list(zip(peaks, (0.7 * time) % 1.0, strict=True))
    rows = [
        f"{t:.3f},{z:.6f},{a:.6f},{b:.6f}" for t, z, (a, b) in zip(time, z_mm, extra, strict=True)
    ]
    return "\n".join([f"t,z_mm,{columns}", *rows]) + "\n"


def cases() -> dict[str, tuple[list[str], dict[str, str]]]:
    """Case name -> (``simulate``'s arguments, files by name). ``{dir}`` in an argument is the
    directory the files are written to."""
    table: dict[str, tuple[list[str], dict[str, str]]] = {}
    for preset in PRESETS:
        for controller in CONTROLLERS:
            table[f"{preset}/{controller}"] = ([preset, "--controller", controller], {})
    phantom = "drake_aob/recordings/heart_phantom_poi.csv"
    periodic = ["--controller", "aob_periodic"]
    variants: dict[str, tuple[list[str], dict[str, str]]] = {
        # Motions.
        "motion/realistic_heart": (["heart", "--motion", "realistic", "--seed", "3"], {}),
        "motion/recorded": (["heart", "--motion-file", phantom], {}),
        "motion/recorded_hold_fast": (
            ["heart", "--motion-file", phantom, "--motion-end", "hold", "--speed", "2"],
            {},
        ),
        "motion/recorded_mirror": (
            ["breathing", "--motion-file", phantom, "--motion-end", "mirror"],
            {},
        ),
        "motion/heart_variability_steps": (
            ["heart", *periodic, "--scenario", "{dir}/variability.yaml"],
            {
                "variability.yaml": "motion:\n  heart_rate_variability: 0.04\n"
                "  heart_rate_variability_frequency: 0.3\n  heart_rate_steps: [[0.4, 1.5]]\n"
            },
        ),
        "motion/breathing_yaml": (
            ["heart", "--scenario", "{dir}/breath.yaml"],
            {"breath.yaml": "motion: {kind: breathing, amplitude: 0.004, frequency: 0.3}\n"},
        ),
        # Rate sources of the periodic AOB.
        "rates/tracked": (["heart", *periodic, "--rates", "tracked"], {}),
        "rates/estimated": (["heart", *periodic, "--rates", "estimated"], {}),
        "rates/true": (["heart", *periodic, "--rates", "true"], {}),
        "rates/constant": (
            ["heart", *periodic, "--heart-rate", "1.3", "--respiration-rate", "0.22"],
            {},
        ),
        "rates/tracked_feedforward": (
            ["heart", "--controller", "aob_feedforward", "--rates", "tracked"],
            {},
        ),
        "rates/estimated_harmonics": (
            [
                "breathing",
                *periodic,
                "--rates",
                "estimated",
                "--heart-harmonics",
                "2",
                "--respiration-harmonics",
                "1",
            ],
            {},
        ),
        "rates/realistic_ecg": (["heart", *periodic, "--motion", "realistic"], {}),
        "rates/recorded_channels": (
            ["heart", *periodic, "--motion-file", "{dir}/rated.csv"],
            {"rated.csv": _rhythm_recording("heart_rate,respiration_rate")},
        ),
        "rates/recorded_ecg": (
            ["heart", *periodic, "--motion-file", "{dir}/ecg.csv"],
            {"ecg.csv": _rhythm_recording("r_peak,ventilation_phase")},
        ),
        "rates/static_known": (["static", *periodic, "--no-estimate-beta"], {}),
        # Surfaces.
        "surface/sphere": (["heart", "--surface", "sphere", "--surface-radius", "0.04"], {}),
        "surface/cylinder_friction": (
            ["breathing", "--surface", "cylinder", "--friction", "0.3"],
            {},
        ),
        "surface/tilt_iiwa": (["heart", "--tilt", "5", "--arm", "iiwa14"], {}),
        "surface/plane_friction": (["breathing", "--friction", "0.1"], {}),
        "surface/recorded_xyz": (
            ["heart", "--motion-file", phantom, "--motion-axes", "xyz", "--arm", "iiwa14"],
            {},
        ),
        "surface/lateral_normal": (
            ["heart", "--scenario", "{dir}/lateral.yaml"],
            {
                "lateral.yaml": "surface:\n  normal: [0.1, 0.0, 1.0]\n"
                "  motion_x: {kind: breathing, amplitude: 0.002, frequency: 0.5}\n"
                "  motion_y: {kind: heart}\n"
            },
        ),
        # Estimators.
        "estimator/beta_breathing": (["breathing", "--estimate-beta"], {}),
        "estimator/all_breathing": (["breathing", "--estimate-tissue"], {}),
        "estimator/all_heart_periodic": (["heart", *periodic, "--estimate-tissue"], {}),
        "estimator/beta_periodic": (["heart", *periodic, "--estimate-beta"], {}),
        "estimator/off_static": (["static", "--no-estimate-beta"], {}),
        # Feed-forward and supervisor.
        "feedforward/aob": (["breathing", "--feedforward"], {}),
        "feedforward/off_on_ff_controller": (
            ["heart", "--controller", "aob_feedforward", "--no-feedforward"],
            {},
        ),
        "supervisor/off": (["heart", "--no-supervisor"], {}),
        "supervisor/off_pi": (["breathing", "--controller", "pi", "--no-supervisor"], {}),
        "supervisor/off_feedforward": (
            ["heart", "--controller", "aob_feedforward", "--no-supervisor"],
            {},
        ),
        "supervisor/noise_free": (["heart", "--noise-std", "0"], {}),
        # Faults.
        **{
            f"fault/{kind}": (["heart", "--fault", f"{kind}:start=0.4"], {})
            for kind in (
                "spike",
                "dropout",
                "nan",
                "stuck",
                "bias-drift",
                "noise-burst",
                "stiffness-jump",
                "contact-loss",
                "arrhythmia",
                "tool-position",
            )
        },
        "fault/two_sensor_faults_feedforward": (
            [
                "heart",
                "--controller",
                "aob_feedforward",
                "--fault",
                "spike:start=0.3",
                "--fault",
                "tool-position:start=0.2",
            ],
            {},
        ),
        # Implementations and tissues.
        "implementation/python_heart": (
            ["heart", "--scenario", "{dir}/python.yaml"],
            {"python.yaml": "implementation: python\n"},
        ),
        "implementation/python_static": (
            ["static", "--scenario", "{dir}/python.yaml"],
            {"python.yaml": "implementation: python\n"},
        ),
        "implementation/python_periodic": (
            ["heart", *periodic, "--scenario", "{dir}/python.yaml"],
            {"python.yaml": "implementation: python\n"},
        ),
        "tissue/gradient": (
            ["breathing", "--scenario", "{dir}/gradient.yaml"],
            {"gradient.yaml": "tissue: {stiffness_gradient: 2.0}\n"},
        ),
        "tissue/hunt_crossley": (
            ["breathing", "--scenario", "examples/scenarios/hunt_crossley_tissue.yaml"],
            {},
        ),
        "tissue/fractional": (
            ["breathing", "--scenario", "{dir}/fractional.yaml"],
            {"fractional.yaml": _fractional_tissue()},
        ),
        "tissue/sinus_arrhythmia_example": (
            ["heart", "--scenario", "examples/scenarios/sinus_arrhythmia_periodic.yaml"],
            {},
        ),
        "tissue/stiffer_static_example": (
            ["static", "--scenario", "examples/scenarios/stiffer_tissue_static.yaml"],
            {},
        ),
        # Arms.
        **{
            f"arm/{arm}/{controller}": (["heart", "--arm", arm, "--controller", controller], {})
            for arm in ("iiwa14", "panda")
            for controller in ("aob", "aob_feedforward", "pi", "impedance", "off")
        },
        "arm/iiwa14/static": (["static", "--arm", "iiwa14"], {}),
        "arm/panda/periodic_tracked": (
            ["heart", "--arm", "panda", *periodic, "--rates", "tracked"],
            {},
        ),
    }
    table.update(variants)
    return table


def _fractional_tissue() -> str:
    """A fractional tissue (the contact the compiled path cannot carry), with a 1 s memory."""
    return "tissue: {model: fractional, parameters: {G: 120.0, r: 0.125, memory_length: 1.0}}\n"


def scenario_of(arguments: list[str], files: dict[str, str], directory: Path):
    """The scenario ``drake-aob simulate`` runs for ``arguments`` (files written first)."""
    from drake_aob.cli import simulate

    for name, text in files.items():
        (directory / name).write_text(text)
    parser = argparse.ArgumentParser()
    simulate.add_arguments(parser)
    argv = [a.replace("{dir}", str(directory)) for a in arguments]
    argv += ["--duration", str(DURATION), "--metrics-start", str(METRICS_START)]
    return simulate.scenario_from_arguments(parser.parse_args(argv))


def grid_indices(times: np.ndarray) -> np.ndarray:
    """The samples on the grid and the last one."""
    grid = np.arange(0.0, times[-1] + 1e-9, GRID)
    indices = np.searchsorted(times, grid - 1e-9)
    return np.unique(np.append(indices[indices < times.size], times.size - 1))


def main() -> None:
    import tempfile

    from drake_aob.scenarios.experiment import simulate

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", type=Path, metavar="DIR", help="also write the full logs here")
    parser.add_argument("--overwrite", action="store_true")
    parser.add_argument("--only", metavar="PREFIX", help="record only the cases starting so")
    parser.add_argument("--add", action="store_true", help="add the cases the file lacks")
    parser.add_argument(
        "--again", action="append", default=[], metavar="NAME", help="with --add: record again"
    )
    parser.add_argument(
        "--commit", help="the commit the code comes from (default: the checkout's HEAD)"
    )
    arguments = parser.parse_args()
    if arguments.again and not arguments.add:
        parser.error("--again is used with --add")
    if (
        REFERENCE.exists()
        and not arguments.overwrite
        and arguments.only is None
        and not arguments.add
    ):
        parser.error(f"{REFERENCE} exists; pass --overwrite to replace it")
    commit = (
        arguments.commit
        or subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    )
    arrays: dict[str, np.ndarray] = {}
    table = cases()
    index = {}
    if arguments.add:
        with np.load(REFERENCE) as data:
            arrays = {key: data[key] for key in data.files if key != "meta"}
            meta = json.loads(str(data["meta"]))
        index = meta["cases"]
    for name, (argv, files) in table.items():
        if arguments.only and not name.startswith(arguments.only):
            continue
        if name in index and name not in arguments.again:
            continue
        with tempfile.TemporaryDirectory() as directory:
            run = simulate(scenario_of(argv, files, Path(directory)))
        signals, parts = {}, []
        for signal, (times, data) in sorted(run.signals.items()):
            keep = grid_indices(times)
            parts += [times[keep], data[:, keep].ravel()]
            signals[signal] = [list(data.shape), int(keep.size)]
        arrays[name] = np.concatenate(parts)
        index[name] = {"argv": argv, "files": files, "signals": signals}
        if arguments.add:
            index[name]["commit"] = commit
        if arguments.full is not None:
            arguments.full.mkdir(parents=True, exist_ok=True)
            full = {f"{s}:t": t for s, (t, _) in run.signals.items()}
            full.update({f"{s}:x": x for s, (_, x) in run.signals.items()})
            np.savez(arguments.full / (name.replace("/", "__") + ".npz"), **full)
        print(f"{name}: {len(signals)} signals, {run.wall_time:.2f} s", flush=True)
    if not arguments.add:
        meta = {"commit": commit, "duration": DURATION, "metrics_start": METRICS_START}
    meta["cases"] = index
    if arguments.only is None:
        np.savez_compressed(REFERENCE, meta=np.array(json.dumps(meta)), **arrays)
        print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size / 1e3:.0f} kB) from {commit}")


if __name__ == "__main__":
    main()

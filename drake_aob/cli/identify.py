"""Fit the tissue models of the paper's Table 1 (and a Prony series) to relaxation tests.

Reads CSV files as instruments write them: columns t, x, f in s, m, N, or unit-suffixed
(t_ms, x_mm, f_mN, ...), or a units row under the header, or any header with --columns and
--units; comma, semicolon or tab separators (decimal commas with the latter two). --resample
puts a glitched clock on a uniform grid; a record of more than 20000 samples is thinned where
that loses nothing (--decimate auto, the default; it says so). Prints a table like the paper's
Table 2: each model's parameters and the mean absolute error of its simulated force (mean +- std
over files when several are given), on the whole record, the transient and the hold.
--cross-validate adds the leave-one-out error of Fig. 4.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from drake_aob.cli.common import add_output_arguments, writable_path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", type=Path, metavar="FILE.csv")
    parser.add_argument(
        "--model",
        default="all",
        metavar="NAME|all",
        help="elastic, kelvin_voigt, kelvin_boltzmann, maxwell, hunt_crossley, fractional or all",
    )
    parser.add_argument(
        "--cross-validate",
        action="store_true",
        help="leave-one-out prediction error (needs >= 2 files)",
    )
    reading = parser.add_argument_group("reading instrument files")
    reading.add_argument(
        "--columns",
        type=mapping,
        metavar="t=NAME,x=NAME,f=NAME",
        help="the file's columns for time, deformation and force",
    )
    reading.add_argument(
        "--units", type=mapping, metavar="t=s,x=mm,f=N", help="the units of those columns"
    )
    reading.add_argument(
        "--resample",
        metavar="DT|auto",
        help="interpolate onto a uniform grid of DT s (auto: the median interval)",
    )
    reading.add_argument(
        "--decimate",
        metavar="auto|N",
        default="auto",
        help="thin a record of more than 20000 samples for the fit (auto, the default: by the "
        "largest factor keeping the deformation path within 0.5 %%; 1: never); it is reported",
    )
    fitting = parser.add_argument_group("fitting")
    fitting.add_argument(
        "--weight-transient",
        action="store_true",
        help="weight the hold so that it counts as much as the transient",
    )
    fitting.add_argument(
        "--fit-exponents",
        action="store_true",
        help="fit Hunt-Crossley's n and the fractional r (instead of the paper's 1.26, 0.125)",
    )
    add_output_arguments(parser)


def mapping(text: str) -> dict[str, str]:
    """argparse type: ``t=...,x=...,f=...`` (any subset)."""
    result = {}
    for item in text.split(","):
        key, separator, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not separator or key not in ("t", "x", "f") or not value or key in result:
            raise argparse.ArgumentTypeError(
                f"{text!r}: give t=..., x=..., f=... (each at most once)"
            )
        result[key] = value
    return result


def run(arguments: argparse.Namespace) -> int:
    import numpy as np

    from drake_aob.cli.common import print_json
    from drake_aob.errors import InvalidParameterError
    from drake_aob.tissue.identification import (
        IdentificationError,
        cross_validate,
        identify_all,
    )
    from drake_aob.tissue.models import MODELS, model_class
    from drake_aob.tissue.relaxation_data import read_relaxation_csv

    names = list(MODELS) if arguments.model == "all" else [model_class(arguments.model).name]
    if arguments.cross_validate and len(arguments.files) < 2:
        raise InvalidParameterError(
            "--cross-validate", f"{len(arguments.files)} file", "used with >= 2 files"
        )
    plot_path = writable_path(arguments.plot, arguments.overwrite) if arguments.plot else None
    resample: float | str | None = arguments.resample
    if resample not in (None, "auto"):
        try:
            resample = float(resample)
        except ValueError:
            raise InvalidParameterError(
                "--resample", resample, "a time step in s, or auto"
            ) from None
    decimate: int | str | None = arguments.decimate
    if decimate not in (None, "auto"):
        try:
            decimate = int(decimate)
        except ValueError:
            raise InvalidParameterError(
                "--decimate", decimate, "an integer >= 1, or auto"
            ) from None
    tests = [
        read_relaxation_csv(
            path,
            columns=arguments.columns,
            units=arguments.units,
            resample=resample,
            decimate=decimate,
        )
        for path in arguments.files
    ]
    options = {
        "weight_transient": arguments.weight_transient,
        "fit_hyperparameters": arguments.fit_exponents,
    }
    per_file = [identify_all(test, names, **options) for test in tests]

    report: dict[str, Any] = {
        "files": [str(path) for path in arguments.files],
        "sample_period_s": [test.sample_period for test in tests],
        "notes": {test.source: list(test.notes) for test in tests if test.notes},
        "models": {},
    }
    predicted: list[dict[str, Any]] = [{} for _ in tests]
    for name in names:
        results = [fits[name] for fits in per_file]
        failures = [
            (test.source, r)
            for test, r in zip(tests, results, strict=True)
            if isinstance(r, IdentificationError)
        ]
        if failures:
            source, error = failures[0]
            report["models"][name] = {"error": f"{source}: {error}"}
            continue
        parameters = [r.model.parameters() for r in results]
        errors = np.array([r.mean_abs_error for r in results])
        entry: dict[str, Any] = {
            "parameters": {
                key: float(np.mean([p[key] for p in parameters])) for key in parameters[0]
            },
            "parameters_std": {
                key: float(np.std([p[key] for p in parameters])) for key in parameters[0]
            },
            "units": MODELS[name].units,
            "mean_abs_error_N": float(errors.mean()),
            "mean_abs_error_std_N": float(errors.std()),
            "transient_error_N": _mean_or_none([r.transient_error for r in results]),
            "hold_error_N": _mean_or_none([r.hold_error for r in results]),
            "per_file": [
                {
                    "file": test.source,
                    "parameters": p,
                    "mean_abs_error_N": r.mean_abs_error,
                    "transient_error_N": _finite_or_none(r.transient_error),
                    "hold_error_N": _finite_or_none(r.hold_error),
                }
                for test, p, r in zip(tests, parameters, results, strict=True)
            ],
        }
        if arguments.cross_validate:
            validation = cross_validate(tests, name, **options)
            entry["cross_validation"] = {
                "mean_abs_error_N": float(validation.mean_abs_errors.mean()),
                "mean_abs_error_std_N": float(validation.mean_abs_errors.std()),
                "per_file": [
                    {
                        "held_out": test.source,
                        "parameters": model.parameters(),
                        "mean_abs_error_N": float(error),
                    }
                    for test, model, error in zip(
                        tests, validation.averaged_models, validation.mean_abs_errors, strict=True
                    )
                ],
            }
            for index, force in enumerate(validation.predicted_forces):
                predicted[index][name] = force
        report["models"][name] = entry

    if arguments.json:
        print_json(report)
    else:
        for source, notes in report["notes"].items():
            for note in notes:
                print(f"{source}: {note}")
        print(format_table(report, several=len(tests) > 1))
    if plot_path is not None:
        from drake_aob.plots.tissue import plot_force_estimates

        fitted = [
            {
                name: fits[name].estimated_force
                for name in names
                if not isinstance(fits[name], IdentificationError)
            }
            for fits in per_file
        ]
        plot_force_estimates(
            tests, fitted, plot_path, predicted=predicted if arguments.cross_validate else None
        )
        if not arguments.json:
            print(f"wrote {plot_path}")
    return 0


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _mean_or_none(values: list[float]) -> float | None:
    finite = [value for value in values if math.isfinite(value)]
    return float(sum(finite) / len(finite)) if finite else None


def _format_parameter(value: float, std: float | None) -> str:
    """``value`` to 4 significant digits, with ``+-std`` to 2 when several files were fitted."""
    return f"{value:.4g}" if std is None else f"{value:.4g}±{std:.2g}"


PARAMETER_WIDTH = 64


def format_table(report: dict[str, Any], *, several: bool) -> str:
    """The Table 2-like text table of an identification report (units in the header note)."""
    from drake_aob.tissue.models import MODELS

    has_validation = any("cross_validation" in entry for entry in report["models"].values())
    header = f"{'Model':<17} {'Parameters (SI units)':<{PARAMETER_WIDTH}} {'Mean error (N)':>16}"
    header += f" {'transient':>9} {'hold':>7}"
    if has_validation:
        header += f" {'Cross-valid. (N)':>17}"
    lines = [header, "-" * len(header)]
    for name, entry in report["models"].items():
        title = MODELS[name].title
        if "error" in entry:
            lines.append(f"{title:<17} not identifiable: {entry['error']}")
            continue
        fixed = set(MODELS[name].fixed_fields)
        parts = []
        for key, value in entry["parameters"].items():
            if key in fixed:
                parts.append(f"{key}={value:.4g}")
            else:
                std = entry["parameters_std"][key] if several else None
                parts.append(f"{key}={_format_parameter(value, std)}")
        error = f"{entry['mean_abs_error_N']:.4f}"
        if several:
            error += f" ± {entry['mean_abs_error_std_N']:.4f}"
        line = f"{title:<17} {', '.join(parts):<{PARAMETER_WIDTH}} {error:>16}"
        for key, width in (("transient_error_N", 9), ("hold_error_N", 7)):
            value = entry[key]
            line += f" {value:>{width}.4f}" if value is not None else f" {'-':>{width}}"
        if has_validation:
            validation = entry["cross_validation"]
            line += (
                f" {validation['mean_abs_error_N']:.4f} ± {validation['mean_abs_error_std_N']:.4f}"
            )
        lines.append(line)
    units = "; ".join(
        f"{MODELS[name].title}: "
        + ", ".join(
            f"{k} {u}" for k, u in MODELS[name].units.items() if k not in MODELS[name].fixed_fields
        )
        for name in report["models"]
    )
    lines.append(f"units: {units}")
    files = report["files"]
    lines.append(
        f"({len(files)} file{'s' if len(files) > 1 else ''}; errors are the mean absolute "
        "difference between measured and simulated force)"
    )
    return "\n".join(lines)

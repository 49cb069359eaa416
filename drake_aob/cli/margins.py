"""Phase and gain margins of a nominal design against a mismatched tissue (paper Fig. 8).

The real tissue is delta times the nominal in one parameter (--case alpha|beta|gamma) or in all
three (--case all); L and the Active Observer stay nominal (paper Eq. 27), as do the periodic
AOB's oscillators and the feed-forward's tissue model. Also reports the mismatch factors nearest
1 at which the closed loop becomes unstable, searched up to 100x.
"""

from __future__ import annotations

import argparse

from drake_aob.cli.common import add_output_arguments, figure_path, finite_float, positive_int
from drake_aob.cli.design_arguments import (
    add_design_arguments,
    design_from_arguments,
    feedforward_from_arguments,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_design_arguments(parser)
    sweep = parser.add_argument_group("mismatch sweep")
    sweep.add_argument(
        "--case",
        required=True,
        choices=("alpha", "beta", "gamma", "all"),
        help="the mismatched parameter (the real tissue's is delta times the design's), or all "
        "three at once",
    )
    sweep.add_argument(
        "--delta-min",
        type=finite_float,
        default=0.8,
        metavar="FACTOR",
        help="smallest mismatch factor delta (> 0; default 0.8)",
    )
    sweep.add_argument(
        "--delta-max",
        type=finite_float,
        default=4.0,
        metavar="FACTOR",
        help="largest mismatch factor delta (default 4)",
    )
    sweep.add_argument(
        "--steps",
        type=positive_int,
        default=161,
        help="number of delta values, end points included (default 161)",
    )
    add_output_arguments(parser)


def run(arguments: argparse.Namespace) -> int:
    import numpy as np

    from drake_aob.cli.common import print_json
    from drake_aob.cli.design import finite_or_none
    from drake_aob.design.robustness import instability_onset, mismatch_sweep
    from drake_aob.errors import InvalidParameterError

    if not 0.0 < arguments.delta_min <= arguments.delta_max:
        raise InvalidParameterError(
            "--delta-min", arguments.delta_min, f"> 0 and <= --delta-max ({arguments.delta_max:g})"
        )
    plot_path = figure_path(arguments.plot, arguments.overwrite) if arguments.plot else None
    design = design_from_arguments(arguments)
    feedforward = feedforward_from_arguments(arguments, design)
    deltas = np.linspace(arguments.delta_min, arguments.delta_max, arguments.steps)
    points = mismatch_sweep(design, arguments.case, deltas, feedforward)
    rows = [
        {
            "delta": point.delta,
            "phase_margin_deg": finite_or_none(point.margins.phase_margin_deg),
            "gain_margin": finite_or_none(point.margins.gain_margin),
            "lower_gain_margin": point.margins.lower_gain_margin,
            "crossover_frequency_hz": finite_or_none(point.margins.crossover_frequency_hz),
            "phase_crossover_frequency_hz": finite_or_none(
                point.margins.phase_crossover_frequency_hz
            ),
            "stable": point.margins.stable,
        }
        for point in points
    ]
    if arguments.json:
        print_json(rows)
    else:
        lower, upper = instability_onset(design, arguments.case, feedforward=feedforward)
        # Where each margin is read says which part of the loop sets it.
        print(f"{'delta':>8} {'PM (deg)':>10} {'at (Hz)':>8} {'GM':>10} {'at (Hz)':>8}  stable")

        def shown(value: float | None, pattern: str) -> str:
            return format(value if value is not None else float("inf"), pattern)

        def at(value: float | None) -> str:
            return f"{'-':>8}" if value is None else f"{value:8.2f}"

        for row in rows:
            print(
                f"{row['delta']:8.4f} {shown(row['phase_margin_deg'], '10.3f')} "
                f"{at(row['crossover_frequency_hz'])} {shown(row['gain_margin'], '10.4g')} "
                f"{at(row['phase_crossover_frequency_hz'])}  {row['stable']}"
            )
        print(
            f"case {arguments.case}: unstable for delta >= "
            + (f"{upper:.4g}" if np.isfinite(upper) else "none up to 100")
            + " and delta <= "
            + (f"{lower:.4g}" if lower > 0 else "none down to 0.01")
        )
    if plot_path:
        from drake_aob.plots.design import plot_mismatch_sweeps

        plot_mismatch_sweeps({arguments.case: points}, plot_path)
        if not arguments.json:
            print(f"wrote {plot_path}")
    return 0

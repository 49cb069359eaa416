"""Identify the six tissue models on the shipped virtual specimens (paper Section 3, Table 2).

    python examples/identify_virtual_specimens.py [--plot specimens.png] [--overwrite]

For each specimen (five trials from a Kelvin-Boltzmann ground truth with a 5 % stiffness spread
between contact points and 5 mN sensor noise) prints each model's mean absolute force error,
mean +- std over the trials, and its leave-one-out cross-validation error.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from drake_aob.tissue.identification import cross_validate, identify_all
from drake_aob.tissue.models import MODELS
from drake_aob.tissue.relaxation_data import read_relaxation_csv
from drake_aob.tissue.specimens import SPECIMENS

DATA = Path(__file__).resolve().parent / "data"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, default=None)
    parser.add_argument("--overwrite", action="store_true")
    arguments = parser.parse_args()
    if arguments.plot and arguments.plot.exists() and not arguments.overwrite:
        parser.error(f"{arguments.plot} exists; pass --overwrite to replace it")
    all_tests, all_fits = [], []
    for name, specimen in SPECIMENS.items():
        tests = [
            read_relaxation_csv(p) for p in sorted(DATA.glob(f"{name.replace('-', '_')}_*.csv"))
        ]
        fits = [identify_all(test) for test in tests]
        print(f"\n{name}: {specimen.description}; ground truth {specimen.model.parameters()}")
        print(f"{'model':<17} {'fit error (N)':>16} {'cross-valid. (N)':>17}")
        for model in MODELS:
            errors = np.array([fit[model].mean_abs_error for fit in fits])
            validation = cross_validate(tests, model).mean_abs_errors
            print(
                f"{MODELS[model].title:<17} {errors.mean():7.4f} ± {errors.std():.4f} "
                f"{validation.mean():8.4f} ± {validation.std():.4f}"
            )
        all_tests.append(tests[0])
        all_fits.append({model: fits[0][model].estimated_force for model in MODELS})
    if arguments.plot:
        from drake_aob.plots.tissue import plot_force_estimates

        plot_force_estimates(all_tests, all_fits, arguments.plot)
        print(f"\nwrote {arguments.plot}")


if __name__ == "__main__":
    main()

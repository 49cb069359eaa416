"""Reproduce the numbers of the paper's Section 4 and 5.2 and print each beside the paper's.

    python examples/reproduce_section4.py [--plot fig8.png] [--overwrite]

* Section 5.2: the feedback gain L for alpha 34.3, beta 200, gamma 0.024, poles at s = -10, and
  its 213 ms rise time.
* Table 3 (Eq. 24 tissue, Qx 1e-7, Qp 1e-4, R 1e-3): with poles z0 = 1 - a T (a = 4, 6, 10.8, the
  reading of docs/paper-reading.md) and with the triple pole whose rise time is the printed label.
* Table 4 (rise time 0.600 s, i.e. a = 6; Qx = 1e-7, 1e-5, 1e-3).
* Fig. 8 (Table 4 tuning Qx = 1e-5): PM and GM against the mismatch factor for the four cases
  and the factor at which each becomes unstable (searched to 100x).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from drake_aob.design.active_observer import (
    Covariances,
    design_active_observer,
    poles_from_specification,
)
from drake_aob.design.loop_transfer import design_margins
from drake_aob.design.plant import ContactPlant
from drake_aob.design.pole_placement import triple_pole_metrics
from drake_aob.design.robustness import MISMATCH_CASES, instability_onset, mismatch_sweep

TABLE_3 = [
    (0.980, 87.53, 7.66, 4.0),
    (0.600, 84.29, 5.92, 6.0),
    (0.225, 57.40, 4.13, 10.8),
    (0.090, 30.73, 3.42, None),
]
TABLE_4 = [(1e-7, 84.29, 5.92), (1e-5, 79.94, 8.92), (1e-3, 41.41, 20.26)]
EQ_24 = ContactPlant.from_parameters(alpha=27.0, beta=190.0, gamma=0.0345)


def section_5_2() -> None:
    plant = ContactPlant.from_parameters(alpha=34.3, beta=200.0, gamma=0.024)
    design = design_active_observer(
        plant, poles_from_specification(plant, pole_s=10.0), Covariances(Qx=1e-9, Qp=1e-5, R=0.01)
    )
    printed = np.array([0.809, -0.019, 0.00076])
    print("Section 5.2: poles at s = -10 for alpha 34.3, beta 200, gamma 0.024")
    print("  L   computed [" + ", ".join(f"{v:.5g}" for v in design.feedback_gain) + "]")
    print(
        "      paper    ["
        + ", ".join(f"{v:.5g}" for v in printed)
        + "]   relative error ["
        + ", ".join(f"{e:+.2%}" for e in design.feedback_gain / printed - 1)
        + "]"
    )
    metrics = design.metrics
    print(
        f"  rise time {metrics.rise_time * 1e3:.1f} ms (paper 213 ms, error "
        f"{metrics.rise_time * 1e3 - 213:+.1f} ms); overshoot {metrics.overshoot_pct:.2f} % "
        "(paper: none)"
    )


def table_3() -> None:
    covariances = Covariances(Qx=1e-7, Qp=1e-4, R=1e-3)
    print("\nTable 3 (Eq. 24 tissue; Qx 1e-7, Qp 1e-4, R 1e-3)")
    print(
        f"  {'row':>6} {'poles':>22} {'rise (s)':>9} {'PM (deg)':>9} {'paper':>7} {'err':>6}"
        f" {'GM':>7} {'paper':>6} {'err':>6}"
    )
    for label, paper_pm, paper_gm, a in TABLE_3:
        specifications = [("rise-time bisection", {"rise_time": label})]
        if a is not None:
            specifications.insert(0, (f"z0 = 1 - {a:g} T", {"pole_z": 1.0 - a * 1e-3}))
        for name, specification in specifications:
            poles = poles_from_specification(EQ_24, **specification)
            margins = design_margins(design_active_observer(EQ_24, poles, covariances))
            rise = triple_pole_metrics(EQ_24, float(poles[0])).rise_time
            print(
                f"  {label:6.3f} {name:>22} {rise:9.3f} {margins.phase_margin_deg:9.2f} "
                f"{paper_pm:7.2f} {margins.phase_margin_deg - paper_pm:+6.2f} "
                f"{margins.gain_margin:7.3f} {paper_gm:6.2f} {margins.gain_margin - paper_gm:+6.2f}"
            )


def table_4() -> None:
    print("\nTable 4 (Eq. 24 tissue; rise time 0.600 s as z0 = 1 - 6 T; Qp 1e-4, R 1e-3)")
    print(
        f"  {'Qx':>6} {'PM (deg)':>9} {'paper':>7} {'err':>6} {'GM':>7} {'paper':>6} {'err':>6}"
        "  lower GM"
    )
    poles = poles_from_specification(EQ_24, pole_z=1.0 - 6e-3)
    for qx, paper_pm, paper_gm in TABLE_4:
        design = design_active_observer(EQ_24, poles, Covariances(Qx=qx, Qp=1e-4, R=1e-3))
        margins = design_margins(design)
        print(
            f"  {qx:6.0e} {margins.phase_margin_deg:9.2f} {paper_pm:7.2f} "
            f"{margins.phase_margin_deg - paper_pm:+6.2f} {margins.gain_margin:7.3f} "
            f"{paper_gm:6.2f} {margins.gain_margin - paper_gm:+6.2f}  "
            f"{margins.lower_gain_margin:.3f}"
        )


def figure_8(plot: Path | None) -> None:
    design = design_active_observer(
        EQ_24,
        poles_from_specification(EQ_24, pole_z=1.0 - 6e-3),
        Covariances(Qx=1e-5, Qp=1e-4, R=1e-3),
    )
    deltas = np.linspace(0.8, 4.0, 161)
    sweeps = {case: mismatch_sweep(design, case, deltas) for case in MISMATCH_CASES}
    print("\nFig. 8 (Table 4 tuning Qx 1e-5): PM (deg) / GM at delta = 0.8, 1, 2, 3, 4")
    for case, points in sweeps.items():
        chosen = [points[round((d - 0.8) / 0.02)] for d in (0.8, 1.0, 2.0, 3.0, 4.0)]
        lower, upper = instability_onset(design, case)
        onset = f"unstable from {upper:.2f}x" if math.isfinite(upper) else "stable up to 100x"
        print(
            f"  {case:>5}: "
            + "  ".join(
                f"{p.margins.phase_margin_deg:6.2f}/{p.margins.gain_margin:5.2f}" for p in chosen
            )
            + f"   {onset}"
            + (f" (and below {lower:.3f}x)" if lower > 0 else "")
        )
    print("  paper: beta destabilises near +300 % (delta 4); alpha and gamma never.")
    if plot is not None:
        from drake_aob.plots.design import plot_mismatch_sweeps

        plot_mismatch_sweeps(sweeps, plot)
        print(f"\nwrote {plot}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, help="write the Fig. 8 counterpart")
    parser.add_argument("--overwrite", action="store_true")
    arguments = parser.parse_args()
    if arguments.plot and arguments.plot.exists() and not arguments.overwrite:
        parser.error(f"{arguments.plot} exists; pass --overwrite to replace it")
    section_5_2()
    table_3()
    table_4()
    figure_8(arguments.plot)


if __name__ == "__main__":
    main()

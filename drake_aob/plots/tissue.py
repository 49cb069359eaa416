"""Measured versus estimated relaxation force, the counterparts of the paper's Figs. 3 and 4."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from drake_aob.plots import new_figure, save_figure
from drake_aob.tissue.models import MODELS
from drake_aob.tissue.relaxation_data import RelaxationTest


def plot_force_estimates(
    tests: Sequence[RelaxationTest],
    fitted: Sequence[Mapping[str, np.ndarray]],
    path: Path,
    *,
    predicted: Sequence[Mapping[str, np.ndarray]] | None = None,
    max_tests: int = 2,
    time_window: float = 2.0,
) -> Path:
    """One panel per test (Fig. 3) and, with ``predicted``, one per cross-validation (Fig. 4).

    ``fitted[i][name]`` is the force of model ``name`` fitted to ``tests[i]``; ``predicted[i]``
    the force its leave-one-out averaged model predicts on ``tests[i]``. The panels show the
    first ``time_window`` seconds, where the models differ (the transient and early relaxation).
    """
    shown = list(range(min(len(tests), max_tests)))
    columns = 2 if predicted else 1
    figure, axes = new_figure(len(shown), columns, width=6.5, height=3.0)
    colours = {name: f"C{index}" for index, name in enumerate(MODELS)}
    for row, index in enumerate(shown):
        panels = [(axes[row][0], fitted[index], "fit")]
        if predicted:
            panels.append((axes[row][1], predicted[index], "cross-validation"))
        for axis, forces, label in panels:
            test = tests[index]
            axis.plot(test.time, test.force, color="k", lw=1.2, label="measured")
            for name, force in forces.items():
                axis.plot(test.time, force, color=colours[name], lw=1.0, label=MODELS[name].title)
            axis.set_title(f"{Path(test.source).name}: {label}", fontsize=9)
            axis.set_xlim(test.time[0], min(test.time[-1], test.time[0] + time_window))
            axis.set_xlabel("time (s)")
            axis.set_ylabel("force (N)")
            axis.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, ncol=2)
    return save_figure(figure, path)

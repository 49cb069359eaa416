"""Least-squares identification of the tissue models from relaxation tests (paper Section 3.3).

Method
------
Each model is fitted in the *discrete-time* linear-in-parameters form of
:mod:`drake_aob.tissue.models` (exact for a deformation that is linear between samples), so no
derivative of a noisy signal is ever formed by finite differences of the force:

* Elastic, Kelvin-Voigt, Hunt-Crossley (``n`` fixed, 1.26) and fractional (``r`` fixed, 0.125):
  the regressors contain only the deformation (robot encoders, nearly noise-free) and the force
  appears only as the target, so ordinary least squares is unbiased.
* Kelvin-Boltzmann and Maxwell: the exact first-order-hold difference equation
  ``f_k = a f_{k-1} + b0 x_k + b1 x_{k-1}`` has the past force as a regressor. Ordinary least
  squares on it is biased by the force-sensor noise (an errors-in-variables problem), so the fit
  is refined by the instrumental-variable method: the instruments are the same regressors built
  from the *simulated* force of the previous estimate, which is correlated with the true force
  and not with the sensor noise (Soderstrom & Stoica, System Identification, 1989, Ch. 8).
  On noise-free data every iteration returns the least-squares solution.

Quality measures as the paper's: the mean absolute force error of the *simulated* fitted model
over the test (Table 2), and leave-one-out cross-validation: parameters averaged over the other
trials predict the force of the held-out one (Fig. 4).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from drake_aob.errors import InvalidParameterError
from drake_aob.tissue.models import MODELS, TissueModel, default_fixed, model_class
from drake_aob.tissue.relaxation_data import RelaxationTest

#: Instrumental-variable refinements after the least-squares start.
INSTRUMENT_ITERATIONS = 4


class IdentificationError(InvalidParameterError):
    """The fitted coefficients of a model do not map to physical parameters."""


@dataclass(frozen=True)
class Identification:
    """A model fitted to one relaxation test.

    Attributes
    ----------
    model : TissueModel
        The fitted model.
    estimated_force : ndarray
        Force of the fitted model simulated over the test's deformation, N.
    mean_abs_error : float
        Mean absolute difference between measured and estimated force, N (Table 2).
    """

    model: TissueModel
    estimated_force: NDArray[np.float64]
    mean_abs_error: float


def _column_scale(regressors: NDArray[np.float64]) -> NDArray[np.float64]:
    scale = np.linalg.norm(regressors, axis=0)
    scale[scale == 0.0] = 1.0
    return scale


def _least_squares(
    regressors: NDArray[np.float64], target: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Ordinary least squares by SVD on equilibrated columns (no normal equations)."""
    scale = _column_scale(regressors)
    return np.linalg.lstsq(regressors / scale, target, rcond=None)[0] / scale


def _instrumental_variables(
    instruments: NDArray[np.float64], regressors: NDArray[np.float64], target: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Basic IV estimate ``(Z' Phi) theta = Z' y``, solved through an orthonormal basis of Z.

    Projecting on ``Q`` of ``Z = Q R`` keeps the conditioning of ``Phi`` rather than squaring it,
    so noise-free data still identify to rounding error.
    """
    scale = _column_scale(regressors)
    basis, _ = np.linalg.qr(instruments / _column_scale(instruments))
    theta = np.linalg.lstsq(basis.T @ (regressors / scale), basis.T @ target, rcond=None)[0]
    return theta / scale


def mean_abs_error(model: TissueModel, test: RelaxationTest) -> float:
    """Mean absolute error (N) of the simulated ``model`` against the measured force."""
    estimate = model.simulate(test.deformation, test.sample_period)
    return float(np.mean(np.abs(estimate - test.force)))


def identify(
    test: RelaxationTest,
    model: str | type[TissueModel],
    *,
    instrument_iterations: int = INSTRUMENT_ITERATIONS,
    **fixed: float,
) -> Identification:
    """Fit one model to one relaxation test.

    Parameters
    ----------
    test : RelaxationTest
        The data.
    model : str or TissueModel subclass
        Model name (``"kelvin_boltzmann"``, ...) or class.
    instrument_iterations : int
        Instrumental-variable refinements for the models with a past-force regressor.
    **fixed : float
        Hyperparameters kept fixed, e.g. ``n=1.3`` for Hunt-Crossley; defaults from the model.

    Returns
    -------
    Identification

    Raises
    ------
    IdentificationError
        If the coefficients map to non-physical parameters (e.g. a negative relaxation time).
    """
    cls = model_class(model) if isinstance(model, str) else model
    hyper = {**default_fixed(cls), **fixed}
    period = test.sample_period
    regressors, target = cls.regression(test.deformation, test.force, period, **hyper)
    coefficients = _least_squares(regressors, target)
    fitted = _model_from(cls, coefficients, period, hyper)
    if cls.uses_past_force():
        for _ in range(instrument_iterations):
            simulated = fitted.simulate(test.deformation, period)
            instruments, _ = cls.regression(test.deformation, simulated, period, **hyper)
            coefficients = _instrumental_variables(instruments, regressors, target)
            fitted = _model_from(cls, coefficients, period, hyper)
    estimate = fitted.simulate(test.deformation, period)
    return Identification(fitted, estimate, float(np.mean(np.abs(estimate - test.force))))


def _model_from(cls: type[TissueModel], coefficients, period: float, hyper: dict) -> TissueModel:
    try:
        return cls.from_coefficients(coefficients, period, **hyper)
    except InvalidParameterError as error:
        raise IdentificationError(
            f"{cls.name} fit", error.value, f"{error.allowed} ({error.field})"
        ) from None


def identify_all(
    test: RelaxationTest, models: Iterable[str] | None = None, **fixed: float
) -> dict[str, Identification | IdentificationError]:
    """Fit every model; a non-physical fit maps to its :class:`IdentificationError`."""
    results: dict[str, Identification | IdentificationError] = {}
    for name in models or MODELS:
        cls = model_class(name)
        own = {key: value for key, value in fixed.items() if key in cls.fixed_fields}
        try:
            results[name] = identify(test, cls, **own)
        except IdentificationError as error:
            results[name] = error
    return results


def average_model(models: Sequence[TissueModel]) -> TissueModel:
    """Model whose parameters are the mean of ``models``' parameters (all of one class)."""
    if not models:
        raise InvalidParameterError("models", "[]", "a non-empty list")
    cls = type(models[0])
    if any(type(model) is not cls for model in models):
        raise InvalidParameterError("models", "mixed classes", "models of one class")
    names = models[0].parameters().keys()
    mean = {name: float(np.mean([model.parameters()[name] for model in models])) for name in names}
    return cls.from_parameters(mean)


@dataclass(frozen=True)
class CrossValidation:
    """Leave-one-out cross-validation of one model over several trials (paper Fig. 4).

    Attributes
    ----------
    averaged_models : list of TissueModel
        For each held-out trial ``i``, the model averaged over the other trials.
    predicted_forces : list of ndarray
        The force each averaged model predicts on its held-out trial, N.
    mean_abs_errors : ndarray
        Mean absolute prediction error on each held-out trial, N.
    """

    averaged_models: list[TissueModel]
    predicted_forces: list[NDArray[np.float64]]
    mean_abs_errors: NDArray[np.float64]


def cross_validate(
    tests: Sequence[RelaxationTest], model: str | type[TissueModel], **fixed: float
) -> CrossValidation:
    """Leave-one-out: average the parameters fitted on all trials but one, predict that one.

    Raises
    ------
    InvalidParameterError
        With fewer than two trials.
    IdentificationError
        If the model cannot be fitted to one of the trials.
    """
    if len(tests) < 2:
        raise InvalidParameterError("trials", len(tests), ">= 2 for cross-validation")
    fitted = [identify(test, model, **fixed).model for test in tests]
    averaged, predicted, errors = [], [], []
    for held_out, test in enumerate(tests):
        mean_model = average_model([m for index, m in enumerate(fitted) if index != held_out])
        estimate = mean_model.simulate(test.deformation, test.sample_period)
        averaged.append(mean_model)
        predicted.append(estimate)
        errors.append(float(np.mean(np.abs(estimate - test.force))))
    return CrossValidation(averaged, predicted, np.array(errors))

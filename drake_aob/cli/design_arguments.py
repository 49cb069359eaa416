"""The design flags shared by ``design``, ``margins`` and ``crosscheck``."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from drake_aob.cli.common import finite_float
from drake_aob.errors import InvalidParameterError

if TYPE_CHECKING:
    from drake_aob.design.active_observer import ActiveObserverDesign

#: Library field name -> command-line flag, so that messages name what the user typed.
FLAGS = {
    "alpha": "--alpha",
    "beta": "--beta",
    "gamma": "--gamma",
    "kv": "--kv",
    "T": "--dt",
    "Qx": "--qx",
    "Qp": "--qp",
    "R": "--r",
    "rise_time": "--rise-time",
    "pole_s": "--pole-s",
    "pole_z": "--pole-z",
}


def add_design_arguments(parser: argparse.ArgumentParser, *, tissue_required: bool = True) -> None:
    tissue = parser.add_argument_group("tissue (Kelvin-Boltzmann) and robot axis")
    tissue.add_argument(
        "--alpha", type=finite_float, required=tissue_required, help="viscosity alpha, N s/m (>= 0)"
    )
    tissue.add_argument(
        "--beta", type=finite_float, required=tissue_required, help="stiffness beta, N/m (> 0)"
    )
    tissue.add_argument(
        "--gamma",
        type=finite_float,
        required=tissue_required,
        help="relaxation time gamma, s (> 0)",
    )
    tissue.add_argument(
        "--kv", type=finite_float, default=10.0, help="inner velocity gain kv, 1/s (default 10)"
    )
    tissue.add_argument(
        "--dt", type=finite_float, default=1e-3, help="control period T, s (default 0.001)"
    )
    poles = parser.add_argument_group("closed-loop poles (exactly one)")
    choice = poles.add_mutually_exclusive_group(required=tissue_required)
    choice.add_argument(
        "--rise-time",
        type=finite_float,
        metavar="S",
        help="triple pole with this 10-90 %% rise time, s",
    )
    choice.add_argument(
        "--pole-s",
        type=finite_float,
        metavar="P",
        help="triple pole at s = -P (P > 0, 1/s), z = exp(-P T)",
    )
    choice.add_argument(
        "--pole-z", type=finite_float, metavar="Z", help="triple discrete pole at z = Z (|Z| < 1)"
    )
    observer = parser.add_argument_group("Active Observer covariances")
    observer.add_argument("--qx", type=finite_float, default=1e-7, help="Qx (default 1e-7)")
    observer.add_argument("--qp", type=finite_float, default=1e-4, help="Qp (default 1e-4)")
    observer.add_argument("--r", type=finite_float, default=1e-3, help="R, N^2 (default 1e-3)")


def design_from_arguments(arguments: argparse.Namespace) -> ActiveObserverDesign:
    """Build the design the flags ask for; errors name the flag."""
    from drake_aob.design.active_observer import (
        Covariances,
        design_active_observer,
        poles_from_specification,
    )
    from drake_aob.design.plant import ContactPlant

    with flag_names():
        plant = ContactPlant.from_parameters(
            arguments.alpha, arguments.beta, arguments.gamma, arguments.kv, arguments.dt
        )
        poles = poles_from_specification(
            plant,
            rise_time=arguments.rise_time,
            pole_s=arguments.pole_s,
            pole_z=arguments.pole_z,
        )
        covariances = Covariances(arguments.qx, arguments.qp, arguments.r)
        return design_active_observer(plant, poles, covariances)


@contextmanager
def flag_names() -> Iterator[None]:
    """Re-raise :class:`InvalidParameterError` with the command-line flag as its field."""
    try:
        yield
    except InvalidParameterError as error:
        if error.field in FLAGS:
            raise InvalidParameterError(FLAGS[error.field], error.value, error.allowed) from None
        raise

"""Relaxation tests as instruments write them: reading, resampling, weighting, fitted exponents."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drake_aob.errors import InvalidDataError
from drake_aob.tissue.identification import identify, identify_all, transient_weights
from drake_aob.tissue.models import Fractional, HuntCrossley, KelvinBoltzmann, Prony
from drake_aob.tissue.relaxation_data import (
    RelaxationTest,
    decimation_factor,
    read_relaxation_csv,
)

ROOT = Path(__file__).resolve().parents[1]
ELASTOMER = ROOT / "examples" / "data" / "elastomer_ramp_hold.csv"
TRUTH = KelvinBoltzmann(27.0, 190.0, 0.0345)


def ramp_and_hold(duration: float = 5.0, period: float = 1e-3, ramp: float = 0.2, depth=0.01):
    time = np.arange(0.0, duration + 1e-12, period)
    return time, depth * np.clip(time / ramp, 0.0, 1.0)


def write(tmp_path, text: str, name: str = "test.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def table(time, x, f, *, header="t,x,f", units_row=None, separator=",", decimal=".") -> str:
    lines = [header] + ([units_row] if units_row else [])
    for values in zip(time, x, f, strict=True):
        lines.append(separator.join(f"{v:.9g}".replace(".", decimal) for v in values))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("header", "units_row", "scale", "extra"),
    [
        ("t,x_mm,f", None, (1, 1e3, 1), {}),
        ("t_ms,x_um,f_mN", None, (1e3, 1e6, 1e3), {}),
        ("t,x,f", "(s),(mm),(N)", (1, 1e3, 1), {}),
        ("t,x,f", "[s],[mm],[mN]", (1, 1e3, 1e3), {}),
        (
            "Time,Pos,Load",
            None,
            (1, 1e3, 1),
            {"columns": {"t": "Time", "x": "Pos", "f": "Load"}, "units": {"x": "mm"}},
        ),
    ],
)
def test_units_from_names_rows_and_flags_are_converted_to_si(
    tmp_path, header, units_row, scale, extra
):
    time, x = ramp_and_hold(1.0)
    f = TRUTH.simulate(x, 1e-3)
    path = write(
        tmp_path,
        table(time * scale[0], x * scale[1], f * scale[2], header=header, units_row=units_row),
    )
    test = read_relaxation_csv(path, **extra)
    np.testing.assert_allclose(test.deformation, x, atol=1e-9)
    np.testing.assert_allclose(test.force, f, rtol=1e-6, atol=1e-9)
    assert test.sample_period == pytest.approx(1e-3)
    assert any("converted to SI" in note for note in test.notes)


@pytest.mark.parametrize("separator", [";", "\t"])
def test_semicolons_tabs_and_decimal_commas(tmp_path, separator):
    time, x = ramp_and_hold(1.0)
    f = TRUTH.simulate(x, 1e-3)
    text = table(time, x, f, header=separator.join("txf"), separator=separator, decimal=",")
    test = read_relaxation_csv(write(tmp_path, text))
    np.testing.assert_allclose(test.force, f, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    ("header", "units_row", "extra", "message"),
    [
        ("Time,x,f", None, {}, "line 1: header lacks a time column: t or t_s, t_ms, t_min"),
        (
            "t,x_mm,f",
            "(s),(m),(N)",
            {},
            "conflicting units (column name says mm, units row says m)",
        ),
        ("t,x,f", None, {"units": {"x": "inch"}}, "unit 'inch' is not a deformation unit"),
        ("t,x,f", None, {"columns": {"x": "Position"}}, "no column 'Position' (given for x"),
    ],
)
def test_reading_errors_name_file_line_and_column(tmp_path, header, units_row, extra, message):
    time, x = ramp_and_hold(0.1)
    path = write(tmp_path, table(time, x, 200 * x, header=header, units_row=units_row))
    with pytest.raises(
        InvalidDataError, match=f"^{path}: .*" + message.replace("(", r"\(").replace(")", r"\)")
    ):
        read_relaxation_csv(path, **extra)


def test_a_units_row_is_no_data_row_but_a_bad_value_still_names_its_line(tmp_path):
    path = write(tmp_path, "t,x,f\n(s),(mm),(N)\n0,0,0\n0.001,abc,0\n")
    with pytest.raises(InvalidDataError, match=r"line 4: column 'x' value 'abc' is not a number"):
        read_relaxation_csv(path)


def test_resampling_a_glitched_clock_preserves_the_relaxation(tmp_path):
    # 20 ms samples with one extra sample 1 ms after the end of the ramp, as in the issue.
    fine_time, fine_x = ramp_and_hold(20.0, 1e-3, ramp=2.0, depth=0.04)
    truth = Prony(300.0, 200.0, 100.0, 0.5, 20.0)
    fine_f = truth.simulate(fine_x, 1e-3)
    kept = sorted({*range(0, fine_time.size, 20), 2001})
    path = write(tmp_path, table(fine_time[kept], fine_x[kept], fine_f[kept]))
    with pytest.raises(InvalidDataError, match=r"line 103: sample interval 0.001 s .*--resample"):
        read_relaxation_csv(path)
    test = read_relaxation_csv(path, resample="auto")
    assert test.sample_period == pytest.approx(0.02) and test.num_samples == 1001
    assert "0.001 s at line 103" in test.notes[0]
    # Linear interpolation of a smooth relaxation: within 1 mN of the exact force on the grid
    # (the force is about 18 N; the 1 ms sample costs nothing because it lies on the hold).
    exact = np.interp(test.time, fine_time, fine_f)
    assert np.max(np.abs(test.force - exact)) < 1e-3
    fitted = identify(test, "prony").model
    for name, value in truth.parameters().items():
        assert fitted.parameters()[name] == pytest.approx(value, rel=0.02), name


def test_multi_step_paths_identify_exactly():
    time = np.arange(0.0, 6.0, 1e-3)
    x = 0.004 * np.clip(time / 0.1, 0, 1) + 0.003 * np.clip((time - 2) / 0.1, 0, 1)
    x -= 0.002 * np.clip((time - 4) / 0.05, 0, 1)
    test = RelaxationTest(time, x, TRUTH.simulate(x, 1e-3))
    fitted = identify(test, "kelvin_boltzmann").model
    for name, value in TRUTH.parameters().items():
        assert fitted.parameters()[name] == pytest.approx(value, rel=1e-8)


@pytest.mark.parametrize("seed", range(3))
def test_fitted_exponents_recover_known_values_from_noisy_data(seed):
    rng = np.random.default_rng(seed)
    time, x = ramp_and_hold(5.0)
    for truth, name in ((HuntCrossley(800.0, 60.0, n=1.6), "n"), (Fractional(150.0, r=0.3), "r")):
        force = truth.simulate(x, 1e-3) + 0.005 * rng.standard_normal(time.size)
        fitted = identify(RelaxationTest(time, x, force), type(truth), fit_hyperparameters=True)
        assert getattr(fitted.model, name) == pytest.approx(getattr(truth, name), rel=0.02)
        assert fitted.mean_abs_error < 0.006


@pytest.mark.parametrize("model", ["elastic", "kelvin_voigt", "hunt_crossley", "fractional"])
def test_weighting_keeps_a_long_hold_from_drowning_the_transient(model):
    # A two-timescale tissue held for 60 s: unweighted, the hold decides the fit of a model
    # that cannot follow both; weighted, the transient (3 s here) counts as much.
    time, x = ramp_and_hold(60.0, 2e-3, ramp=0.5)
    test = RelaxationTest(time, x, Prony(250.0, 150.0, 80.0, 0.05, 8.0).simulate(x, 2e-3))
    weights = transient_weights(test)
    mask = test.loading_mask()
    assert test.time[mask][-1] == pytest.approx(0.5 + 2.5, abs=0.01)
    assert weights[mask].sum() == pytest.approx(weights[~mask].sum())
    plain = identify(test, model)
    weighted = identify(test, model, weight_transient=True)
    assert weighted.transient_error < 0.8 * plain.transient_error
    assert math.isfinite(weighted.hold_error) and weighted.hold_error > plain.hold_error


def test_long_records_are_decimated_where_that_loses_nothing():
    time, x = ramp_and_hold(60.0, 1e-3, ramp=1.0)
    factor = decimation_factor(time, x, max_samples=20000)
    assert factor > 1
    assert 1.0 / (factor * 1e-3) >= 20  # the ramp keeps at least 20 samples
    assert decimation_factor(time[:1000], x[:1000], max_samples=20000) == 1


def test_fractional_memory_follows_the_record():
    time, x = ramp_and_hold(30.0, 5e-3)
    test = RelaxationTest(time, x, Fractional(150.0, memory_length=30.0).simulate(x, 5e-3))
    assert identify(test, "fractional").model.memory_length == pytest.approx(30.0)


def test_the_shipped_instrument_file_reads_with_two_flags_and_prony_wins(run_cli):
    code, _, err = run_cli("identify", str(ELASTOMER))
    assert code == 2 and "--columns" in err
    code, out, _ = run_cli(
        "identify",
        str(ELASTOMER),
        "--columns",
        "t=Time,x=Extension,f=Load",
        "--resample",
        "auto",
        "--model",
        "all",
    )
    assert code == 0
    assert "read x in mm" in out and "resampled onto a uniform 0.02 s grid" in out
    test = read_relaxation_csv(
        ELASTOMER, columns={"t": "Time", "x": "Extension", "f": "Load"}, resample="auto"
    )
    errors = {name: r.mean_abs_error for name, r in identify_all(test).items()}
    assert min(errors, key=errors.get) == "prony" and errors["prony"] < 0.01


def test_implausible_units_and_negated_force_are_refused_with_a_hint(tmp_path):
    time, x = ramp_and_hold(0.1)
    with pytest.raises(InvalidDataError, match=r"not plausible .* --units x=mm"):
        read_relaxation_csv(write(tmp_path, table(time, 1e3 * x, 200 * x)))
    # 5 mm deep (half the ramp) on 100 N/m, the force's sign turned: -0.5 N at the deepest.
    with pytest.raises(InvalidDataError, match=r"line 102: force -0.5 N is negative .* negate"):
        read_relaxation_csv(write(tmp_path, table(time, x, -100 * x), "negated.csv"))

"""`drake-aob compare`: controllers side by side, its JSON contract and its metrics."""

from __future__ import annotations

import json

from drake_aob.cli import compare
from drake_aob.scenarios.controllers import CONTROLLERS
from drake_aob.studies.comparison import ROW_KEYS


def test_compare_json_contract_on_moving_tissue(run_cli, tmp_path):
    plot = tmp_path / "compare.png"
    code, out, _ = run_cli(
        "compare",
        "breathing",
        "--controllers",
        "aob,pi,off",
        "--duration",
        "7",
        "--json",
        "--plot",
        str(plot),
    )
    rows = json.loads(out)
    assert code == 0 and [row["controller"] for row in rows] == ["aob", "pi", "off"]
    for row in rows:
        assert set(ROW_KEYS) <= set(row)
        # No step on moving tissue: no overshoot, no settling.
        assert row["overshoot_pct"] is None and row["settling_time_s"] is None
    aob, pi, off = rows
    assert aob["compensation_ratio"] > 0.9 and aob["phase_margin_deg"] > 30.0
    assert pi["compensation_ratio"] < aob["compensation_ratio"]
    assert off["compensation_ratio"] is None and off["phase_margin_deg"] is None
    assert plot.stat().st_size > 10_000


def test_compare_static_reports_the_step(run_cli):
    code, out, _ = run_cli(
        "compare", "static", "--controllers", "aob,impedance", "--duration", "4", "--json"
    )
    rows = json.loads(out)
    assert code == 0
    for row in rows:
        assert row["compensation_ratio"] is None
        assert row["overshoot_pct"] is not None and row["settling_time_s"] < 3.0


def test_compare_knows_every_named_controller():
    assert compare.controller_list(compare.DEFAULT_CONTROLLERS) == list(CONTROLLERS)


def test_bad_compare_input(run_cli):
    for argv, message in (
        (["--controllers", "aob,aob"], "distinct names"),
        (["--controllers", "lqr"], "distinct names"),
        (["--heart-rate", "9"], "--heart-rate"),
    ):
        code, out, err = run_cli("compare", "heart", *argv)
        assert code == 2 and out == "" and message in err and err.count("\n") == 1

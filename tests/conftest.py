"""Shared test fixtures."""

from __future__ import annotations

import pytest

from drake_aob.cli.main import main


@pytest.fixture
def run_cli(capsys):
    """Run ``drake-aob`` in-process: ``run_cli(*argv) -> (exit code, stdout, stderr)``."""

    def run(*argv: str) -> tuple[int, str, str]:
        try:
            code = main(list(argv))
        except SystemExit as exit_:
            code = exit_.code
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run

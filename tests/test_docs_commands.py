"""Every command the README and the user guide show runs as written (on a copy of the repository's
example files, so that nothing in the checkout is written)."""

from __future__ import annotations

import glob
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = ("README.md", "docs/user-guide.md")


def command_blocks() -> list[tuple[str, list[str]]]:
    """The ``sh`` blocks of the documents made only of ``drake-aob`` commands (the quick start's
    install-and-run lines are what CI itself runs)."""
    blocks = []
    for document in DOCUMENTS:
        text = (ROOT / document).read_text()
        for index, block in enumerate(re.findall(r"```sh\n(.+?)```", text, re.S)):
            lines = [" ".join(line.split()) for line in block.replace("\\\n", " ").splitlines()]
            lines = [line for line in lines if line]
            if lines and all(line.startswith("drake-aob ") for line in lines):
                blocks.append((f"{document}#{index}", lines))
    return blocks


BLOCKS = command_blocks()


def test_the_documents_show_commands():
    assert len(BLOCKS) >= 5 and sum(len(lines) for _, lines in BLOCKS) >= 15


@pytest.mark.parametrize("lines", [lines for _, lines in BLOCKS], ids=[name for name, _ in BLOCKS])
def test_documented_commands_run_as_written(lines, run_cli, tmp_path, monkeypatch):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    for line in lines:
        words = []
        for word in shlex.split(line)[1:]:
            # The shell would expand the file patterns.
            words += sorted(glob.glob(word)) if "*" in word else [word]
        code, _, err = run_cli(*words)
        assert code == 0, f"{line}: {err}"

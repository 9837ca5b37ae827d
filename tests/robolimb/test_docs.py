"""The python code blocks of the Robo-Limb and listener docs run."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"
PAGES = [DOCS / "backends" / "robolimb.md", DOCS / "listener.md"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_python_blocks_run(page: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, f"{page} has no python block"
    for block in blocks:
        exec(compile(block, str(page), "exec"), {})


def test_listener_doc_example_prints_what_it_says(capsys: pytest.CaptureFixture[str]) -> None:
    text = (DOCS / "listener.md").read_text(encoding="utf-8")
    block = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    exec(compile(block, "listener.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["0.49", "36.8"]

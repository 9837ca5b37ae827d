"""The listener page's example prints what the page says it prints (tests/test_docs.py runs
every block; this one also checks the output)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_listener_doc_example_prints_what_it_says(capsys: pytest.CaptureFixture[str]) -> None:
    text = (DOCS / "listener.md").read_text(encoding="utf-8")
    block = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    exec(compile(block, "listener.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["0.49", "36.8"]
    assert "# 0.49 36.8" in block

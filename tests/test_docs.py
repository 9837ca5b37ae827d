"""Code blocks in the README and docs run as written (one namespace per file)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


@pytest.mark.parametrize("path", [p for p in FILES if BLOCK.search(p.read_text(encoding="utf-8"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_python_blocks_run(path: Path) -> None:
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for i, block in enumerate(BLOCK.findall(path.read_text(encoding="utf-8"))):
        try:
            exec(compile(block, f"{path.name}[block {i}]", "exec"), namespace)
        except Exception as exc:
            raise AssertionError(f"{path.relative_to(ROOT)} block {i} failed: {exc!r}") from exc


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("path", [*FILES, ROOT / "benchmarks" / "README.md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path: Path) -> None:
    broken = [target for target in LINK.findall(path.read_text(encoding="utf-8"))
              if "://" not in target and not (path.parent / target).exists()]
    assert not broken, f"{path.relative_to(ROOT)} links to missing files: {broken}"


def test_url_table_lists_every_builtin_backend() -> None:
    from handctl.registry import BUILTIN_BACKENDS

    rows = [line for line in (ROOT / "docs" / "urls.md").read_text(encoding="utf-8").splitlines() if line.startswith("| `")]
    prefixes = [spec.key if "://" in spec.key else spec.key + "://" for spec in BUILTIN_BACKENDS]
    missing = [p for p in prefixes if not any(row.startswith(f"| `{p}") for row in rows)]
    assert not missing, f"docs/urls.md has no row for {missing}"


def test_cli_page_lists_every_subcommand() -> None:
    from handctl.cli import build_parser

    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    missing = [name for name in sub.choices if f"`handctl {name}" not in text]  # type: ignore[union-attr]
    assert not missing, f"docs/cli.md does not describe: {missing}"

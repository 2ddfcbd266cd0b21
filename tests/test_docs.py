"""Runs the Python examples of the docs, so they cannot rot."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).parents[1] / "docs"


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.DOTALL)


@pytest.mark.parametrize("doc", ["testing.md"])
def test_doc_examples_run(doc: str) -> None:
    blocks = _python_blocks(DOCS / doc)
    assert blocks
    for block in blocks:
        exec(compile(block, str(DOCS / doc), "exec"), {"__name__": "docs_example"})

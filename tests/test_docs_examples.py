"""The Python examples of docs/architecture.md run as written."""

from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def _blocks(heading: str) -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    section = text.split(f"### {heading}", 1)[1].split("\n## ", 1)[0].split("\n### ", 1)[0]
    return [b.split("```", 1)[0] for b in section.split("```python\n")[1:]]


@pytest.mark.parametrize("heading", ["Stepping a mission", "Writing a strategy"])
def test_architecture_examples_run(heading, capsys):
    blocks = _blocks(heading)
    assert blocks, heading
    for code in blocks:
        assert len(code.strip().splitlines()) <= 30
        exec(compile(code, f"{DOC.name}: {heading}", "exec"), {"__name__": "__doc_example__"})

"""The Python examples of docs/architecture.md run as written."""

from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def _blocks(heading: str) -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    section = text.split(f"### {heading}", 1)[1].split("\n## ", 1)[0].split("\n### ", 1)[0]
    return [b.split("```", 1)[0] for b in section.split("```python\n")[1:]]


@pytest.mark.parametrize("heading", ["Stepping a mission", "Writing a strategy", "Batched worlds"])
def test_architecture_examples_run(heading, capsys):
    blocks = _blocks(heading)
    assert blocks, heading
    for code in blocks:
        assert len(code.strip().splitlines()) <= 30
        exec(compile(code, f"{DOC.name}: {heading}", "exec"), {"__name__": "__doc_example__"})


def test_the_robots_guide_fleet_file_validates(tmp_path):
    """docs/robots.md's fleet file, with its key files made as the guide says, is a valid fleet file."""
    import secrets

    import yaml

    from swarmshape.fleet.config import load_fleet

    text = (DOC.parent / "robots.md").read_text(encoding="utf-8")
    block = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    data = yaml.safe_load(block)
    (tmp_path / "keys").mkdir()
    for sender in [data["central"], data["camera"], *data["robots"]]:
        (tmp_path / sender["key_file"]).write_text(secrets.token_hex(32) + "\n")
    path = tmp_path / "fleet.yaml"
    path.write_text(block)
    fleet, keys = load_fleet(path)
    assert [r.id for r in fleet.robots] == [1, 2] and len(keys) == 4
    assert fleet.robots[0].hardware.sonars is not None and fleet.robots[1].hardware.sonar_board is not None


def test_the_envs_guide_example_runs():
    pytest.importorskip("gymnasium")
    pytest.importorskip("pettingzoo")
    text = (DOC.parent / "envs.md").read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    assert len(blocks) == 2  # one env, and many worlds at once
    for code in blocks:
        exec(compile(code, "envs.md", "exec"), {"__name__": "__doc_example__"})

"""Built-in scenario library, loadable by name (``load_scenario("ch4-six")``).

Each built-in is a YAML file in this package; a name that is not built in is
read as a path.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..config import Scenario, apply_overrides, parse_scenario, read_yaml
from ..errors import ScenarioError

__all__ = ["list_scenarios", "load_scenario", "scenario_path", "builtin_names"]


def builtin_names() -> list[str]:
    """Names of the built-in scenarios."""
    files = resources.files(__package__)
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """Path of a built-in scenario by name, or the given file path."""
    text = str(name_or_path)
    if text in builtin_names():
        return Path(str(resources.files(__package__) / f"{text}.yaml"))
    p = Path(text)
    if p.exists():
        return p
    raise ScenarioError(
        f"{text}: no such file and not a built-in scenario (built-ins: {', '.join(builtin_names())})"
    )


def load_scenario(name_or_path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Load a built-in scenario by name or a scenario file by path, with ``KEY=VALUE`` overrides."""
    path = scenario_path(name_or_path)
    data = read_yaml(path)
    if overrides:
        data = apply_overrides(data, overrides)
    return parse_scenario(data, source=str(path))


def list_scenarios() -> list[tuple[str, str]]:
    """``(name, one-line description)`` of every built-in scenario."""
    out = []
    for name in builtin_names():
        sc = load_scenario(name)
        out.append((name, sc.description.strip().split("\n")[0]))
    return out

"""Bounds on everything swarmshape reads, and a YAML reader that enforces them.

Every input (scenario and sweep files, ``--set`` values, Parquet tables given
to ``stats``) is bad input until checked. The limits below keep a hostile or
mistyped file from exhausting memory or time before validation can say what
is wrong; each is documented in ``docs/scenarios.md``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from .errors import ScenarioError

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_YAML_DEPTH",
    "MAX_YAML_NODES",
    "MAX_AGENTS",
    "MAX_OBSTACLES",
    "MAX_VERTICES",
    "MAX_LIST_ITEMS",
    "MAX_GRID_CELLS",
    "MAX_FINE_GRID_CELLS",
    "MAX_START_LATTICE",
    "MAX_STEPS",
    "MAX_COORDINATE",
    "MAX_INT",
    "MAX_NAME_LENGTH",
    "MAX_SWEEP_CELLS",
    "load_yaml_text",
    "read_yaml_file",
    "short_repr",
]

#: A scenario or sweep file larger than this is refused unread (the largest
#: built-in scenario is under 4 KiB; 5,000 circular obstacles take 220 KiB).
MAX_FILE_BYTES = 1024 * 1024
#: Deepest nesting of YAML collections; a scenario nests at most 6 deep.
MAX_YAML_DEPTH = 32
#: Nodes (scalars and collections) after alias expansion; aliases make a
#: 1 KiB file expand to gigabytes. 5,000 circular obstacles take 45,000;
#: building the Python objects costs about 25 us a node.
MAX_YAML_NODES = 100_000
#: Largest swarm; the thesis's largest is 1,000 agents.
MAX_AGENTS = 100_000
#: Obstacles per scenario (validation builds each one's geometry).
MAX_OBSTACLES = 5_000
#: Vertices of one polygon (obstacle, start or waypoint list).
MAX_VERTICES = 10_000
#: Targets, faults and other short lists.
MAX_LIST_ITEMS = 10_000
#: Cells of the world's segment grid (the coarse one, sized by the sensor
#: range): a scenario needing more is refused.
MAX_GRID_CELLS = 1_000_000
#: Cells of the fine segment grid of short queries (two int64 per cell: 64 MB
#: at the cap); beyond, those queries use the coarse grid.
MAX_FINE_GRID_CELLS = 4_000_000
#: Candidate points of the start lattice (three float64 arrays of this size).
MAX_START_LATTICE = 4_000_000
#: Steps of one run (``max_time / dt``): at the default dt, 50,000 s.
MAX_STEPS = 1_000_000
#: Largest absolute coordinate or length, in the file's units; squares of
#: such lengths stay far from float overflow.
MAX_COORDINATE = 1e7
#: Largest integer accepted anywhere (seeds, counts, strategy parameters).
MAX_INT = 2**63 - 1
#: Longest scenario name; run-directory names are derived from it.
MAX_NAME_LENGTH = 200
#: Cells of one sweep (scenario x strategy x N x seed).
MAX_SWEEP_CELLS = 100_000

#: Longest rendering of a value inside an error line.
_REPR_CHARS = 60


def short_repr(value: Any) -> str:
    """A bounded one-line ``repr`` for error messages, safe for huge integers."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"an integer of {value.bit_length()} bits"
    if isinstance(value, dict | list | tuple | set) and len(value) > 20:
        return f"a {type(value).__name__} of {len(value)} items"
    try:
        text = repr(value)
    except (ValueError, RecursionError):
        return f"a {type(value).__name__}"
    text = text.replace("\n", " ")
    return text if len(text) <= _REPR_CHARS else text[: _REPR_CHARS - 3] + "..."


_Loader = yaml.CSafeLoader if getattr(yaml, "__with_libyaml__", False) else yaml.SafeLoader
_OPEN = (yaml.SequenceStartEvent, yaml.MappingStartEvent)
_CLOSE = (yaml.SequenceEndEvent, yaml.MappingEndEvent)


def _scan_events(text: str, source: str) -> None:
    """Check nesting depth and the node count with aliases expanded, in one streaming pass.

    The event parser is iterative, so this pass is safe on any input; it
    keeps the size of every anchored node so an alias counts as the whole
    node it repeats (a 1 KiB "billion laughs" file counts its billions).
    """
    sizes: list[int] = []  # nodes so far in each open collection
    anchors: dict[str, int] = {}
    open_anchor: list[str | None] = []
    total = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, _OPEN):
            if len(sizes) >= MAX_YAML_DEPTH:
                line = event.start_mark.line + 1 if event.start_mark else 0
                raise ScenarioError(f"{source}: nesting deeper than {MAX_YAML_DEPTH} levels at line {line}")
            sizes.append(1)
            open_anchor.append(event.anchor)
            continue
        if isinstance(event, _CLOSE):
            size = sizes.pop()
            anchor = open_anchor.pop()
            if anchor is not None:
                anchors[anchor] = size
        elif isinstance(event, yaml.ScalarEvent):
            size = 1
            if event.anchor is not None:
                anchors[event.anchor] = 1
        elif isinstance(event, yaml.AliasEvent):
            size = anchors.get(event.anchor, 1)
        else:
            continue
        if sizes:
            sizes[-1] += size
        else:
            total += size
        if total + sum(sizes) > MAX_YAML_NODES:
            raise ScenarioError(f"{source}: more than {MAX_YAML_NODES:,} YAML nodes once aliases are expanded")


def load_yaml_text(text: str, source: str) -> Any:
    """Parse YAML text within the limits above.

    Raises
    ------
    ScenarioError
        One line naming ``source`` for syntax errors, bad tags, too deep a
        nesting or too many nodes.
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(f"{source}: larger than {MAX_FILE_BYTES // (1024 * 1024)} MiB")
    try:
        _scan_events(text, source)
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a safe loader
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = exc.problem or "invalid YAML"
        raise ScenarioError(f"{source}: YAML syntax error{where}: {problem}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{source}: YAML error: {_first_line(exc)}") from None
    except (ValueError, TypeError, OverflowError, AttributeError, KeyError, IndexError) as exc:
        # a tag whose text does not convert (``!!int abc``, a 5,000-digit
        # integer; PyYAML's ``!!timestamp x`` fails with AttributeError)
        raise ScenarioError(f"{source}: a value cannot be read ({_first_line(exc)})") from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().split("\n")[0]
    return text[:100] or type(exc).__name__


def read_yaml_file(path: str | Path) -> Any:
    """Read a YAML file within the limits; every problem is one line naming the file."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ScenarioError(f"{p}: is a directory, not a file")
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{p}: larger than {MAX_FILE_BYTES // (1024 * 1024)} MiB")
        with open(p, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such file") from None
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot be read ({exc.strerror or type(exc).__name__})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{p}: not UTF-8 text") from None
    return load_yaml_text(text, str(p))


def is_finite_number(v: Any) -> bool:
    """True for an int (not bool) within ``MAX_INT`` in magnitude, or a finite float."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    if isinstance(v, int):
        return abs(v) <= MAX_INT
    return math.isfinite(v)

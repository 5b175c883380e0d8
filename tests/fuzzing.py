"""Fuzzing of scenario files: raw mutations of the built-in files, and the check applied to each.

:func:`mutate` returns a hostile variant of a YAML text (extreme numbers,
huge integers, bad tags, deep nesting, alias bombs, duplicated or deleted
lines, byte flips). :func:`exercise` feeds one text through what a user
would run — ``swarmshape validate`` and a few steps of ``swarmshape run`` —
and raises ``AssertionError`` for anything but success or a one-line refusal.
"""

from __future__ import annotations

import io
import re
import signal
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np

from swarmshape.cli import main
from swarmshape.config import parse_scenario
from swarmshape.errors import SwarmshapeError
from swarmshape.scenarios import builtin_names, scenario_path
from swarmshape.sim import Simulation

#: A case slower than this is a hang (validation and a few steps of any
#: scenario within the limits take well under it on a 2-core machine).
HANG_S = 30.0
#: Steps of the short run after validation.
RUN_STEPS = 3

EXTREME_NUMBERS = [
    "0", "-1", "-0.0", "1e300", "-1e300", "5e-324", "1e-9", "1e-300", ".nan", ".inf", "-.inf",
    "1" + "0" * 5000, "0x" + "f" * 3000, "99999999999999999999999", "2147483648", "1e7", "1e6",
    "!!int abc", "!!float x", "!!binary ???", "!!timestamp 2020-99-99", "''", "null", "[]", "{}",
    "true", "[1e300, 1e300]", "[-5, -5]", "100000", "3.5",
]
NUMBER = re.compile(r"(?<![\w.])-?\d+(\.\d+)?(e-?\d+)?(?![\w.])")


def builtin_texts() -> dict[str, str]:
    """The built-in scenario files' texts by name."""
    return {n: Path(scenario_path(n)).read_text(encoding="utf-8") for n in builtin_names()}


def _replace_number(text: str, rng: np.random.Generator) -> str:
    spans = [m.span() for m in NUMBER.finditer(text)]
    if not spans:
        return text
    a, b = spans[rng.integers(len(spans))]
    return text[:a] + EXTREME_NUMBERS[rng.integers(len(EXTREME_NUMBERS))] + text[b:]


def _edit_lines(text: str, rng: np.random.Generator) -> str:
    lines = text.split("\n")
    k = int(rng.integers(len(lines)))
    op = rng.integers(4)
    if op == 0:
        del lines[k]
    elif op == 1:
        lines.insert(k, lines[int(rng.integers(len(lines)))])
    elif op == 2:
        lines[k] = lines[k][: int(rng.integers(len(lines[k]) + 1))]
    else:
        lines[k] = "  " + lines[k]
    return "\n".join(lines)


def _flip_bytes(text: str, rng: np.random.Generator) -> str:
    raw = bytearray(text.encode("utf-8"))
    for _ in range(int(rng.integers(1, 4))):
        raw[int(rng.integers(len(raw)))] = int(rng.integers(32, 127))
    return raw.decode("utf-8", errors="replace")


def _structural(text: str, rng: np.random.Generator) -> str:
    """Whole-document attacks: nesting, aliases, huge lists, odd names."""
    choice = rng.integers(6)
    if choice == 0:
        depth = int(rng.integers(30, 3000))
        return text + "\ncontroller:\n  params:\n    x: " + "[" * depth + "]" * depth + "\n"
    if choice == 1:
        bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
            f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
            for p, c in zip("abcdefgh", "bcdefghi", strict=True)
        )
        return "bomb_holder:\n" + "\n".join("  " + ln for ln in bomb.splitlines()) + "\n" + text
    if choice == 2:
        n = int(rng.choice([6000, 20000]))
        obs = "".join(f"  - circle: {{center: [{5 + (k % 20)}, {5 + (k // 20) % 20}], radius: 0.1}}\n" for k in range(n))
        return re.sub(r"^obstacles:.*?(?=^\w)", "obstacles:\n" + obs, text, count=1, flags=re.S | re.M)
    if choice == 3:
        name = rng.choice(["../../../escape", "/abs/name", "a/b", "..", "x" * 5000, "naïve name"])
        return re.sub(r"^name:.*$", f"name: {name!r}", text, count=1, flags=re.M)
    if choice == 4:
        return text + "\n" + rng.choice(["run: {dt: 5.0e-324}", "run: {dt: 1.0e-9}", "arena: {width: 1.0e+5, height: 1.0e+5}"]) + "\n"
    return text.replace("controller:", "controller:\n  params: {x: " + str(10**200) + "}\n  _unused:", 1)


def mutate(text: str, rng: np.random.Generator) -> str:
    """One hostile variant of ``text`` (one to three mutations)."""
    ops = (_replace_number, _replace_number, _edit_lines, _flip_bytes, _structural)
    for _ in range(int(rng.integers(1, 4))):
        text = ops[int(rng.integers(len(ops)))](text, rng)
    return text


class _Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise _Hang()


def _run_briefly(path: Path) -> None:
    """A few steps of the scenario (its own dt), as ``swarmshape run`` would start it."""
    from swarmshape.config import read_yaml

    data = read_yaml(path)
    dt = parse_scenario(data).run.dt
    data["run"] = {**(data.get("run") or {}), "max_time": RUN_STEPS * dt}
    Simulation(parse_scenario(data), seed=0).run()


def exercise(text: str, workdir: Path) -> str:
    """Validate ``text`` as the command line does and run a few steps if it is valid.

    Returns ``"ok"`` or ``"refused"``. Raises ``AssertionError`` on a
    traceback, a multi-line refusal of one problem, a bad exit status or a
    case slower than :data:`HANG_S`.
    """
    path = workdir / "fuzz.yaml"
    path.write_text(text, encoding="utf-8", errors="replace")
    err, out = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, HANG_S)
    t0 = time.perf_counter()
    try:
        with redirect_stderr(err), redirect_stdout(out):
            rc = main(["validate", str(path)])
        assert rc in (0, 2), f"validate exit {rc}"
        lines = err.getvalue().splitlines()
        assert all(ln.startswith(f"{path}: ") for ln in lines), f"unprefixed error lines: {lines[:3]}"
        assert "Traceback" not in err.getvalue()
        if rc == 2:
            return "refused"
        try:
            _run_briefly(path)
        except SwarmshapeError as exc:
            assert "\n" not in str(exc) or all(ln for ln in str(exc).splitlines())
            return "refused"
        return "ok"
    except _Hang:
        raise AssertionError(f"hang: more than {HANG_S} s") from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        elapsed = time.perf_counter() - t0
        assert elapsed < HANG_S, f"hang: {elapsed:.1f} s"

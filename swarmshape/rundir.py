"""Run directories that never cost the user a file.

A run directory is recognised by its manifest, ``.swarmshape-run.json``, which
names the files swarmshape wrote there. Writing a run:

1. :meth:`RunDirWriter.open` checks the target before any work is done: a
   missing or empty directory, or an earlier run directory holding nothing but
   the files its manifest names, may be replaced; a file, a symbolic link or a
   directory holding anything else is refused with one line. It then removes
   the staging directories of killed runs beside the target and creates a new
   one (which also proves the parent is writable).
2. The caller writes the outputs into :attr:`RunDirWriter.staging`.
3. :meth:`RunDirWriter.commit` writes the manifest and swaps the staging
   directory into place with two renames; of the earlier run only the files
   its manifest names are deleted.

Only names swarmshape itself writes (:data:`OWNED_NAMES`) are ever taken from
a manifest, so a copied or edited manifest cannot make swarmshape delete a
user's file.
"""

from __future__ import annotations

import json
import os
import re
import socket
import tempfile
import time
from pathlib import Path

from .errors import ScenarioError

__all__ = [
    "MANIFEST",
    "OWNED_NAMES",
    "RunDirWriter",
    "safe_name",
    "is_run_directory",
    "clean_stale_staging",
    "abort_open_writers",
    "add_to_run",
]

MANIFEST = ".swarmshape-run.json"
#: Written first into every staging directory: who made it, so a later run
#: can tell a killed run's leftovers from one still being written.
STAGING_MARKER = ".swarmshape-staging.json"
#: Every name swarmshape writes into a run directory.
OWNED_NAMES = frozenset(
    {
        "summary.json", "timeseries.parquet", "trajectory.npz", "events.jsonl", "scenario.yaml", "map.npz",
        "estimates.npz", "replay.mp4", "replay.mcap", "replay.html", "trajectory.png", "metrics.png", "region.png", "formation.png", "animation.gif",
        MANIFEST, STAGING_MARKER,
    }
)
#: A staging directory older than this is stale even if its process id is
#: alive again (ids are reused) or it was made on another host.
STALE_AFTER_S = 24 * 3600.0
#: Longest file-name component derived from a scenario name.
MAX_SAFE_NAME = 100
_STAGING_RE = re.compile(r"^\..+\.(tmp|old)-(\d+)-[A-Za-z0-9_]+$")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def safe_name(text: str, fallback: str = "scenario") -> str:
    """``text`` as one safe file-name component.

    Separators, control characters and anything outside ``[A-Za-z0-9._+-]``
    become ``_``; leading dots are dropped (no ``..``, no hidden names); the
    result is at most :data:`MAX_SAFE_NAME` characters and never empty.
    """
    name = _UNSAFE.sub("_", str(text)).lstrip(".")
    name = name.replace("..", "_")[:MAX_SAFE_NAME].strip("_") or fallback
    return name


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _manifest_files(path: Path) -> set[str] | None:
    """Owned names listed in ``path``'s manifest, or ``None`` when it has no readable one."""
    try:
        data = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list):
        return None
    return {f for f in files if isinstance(f, str) and f in OWNED_NAMES} | {MANIFEST}


def is_run_directory(path: str | Path) -> bool:
    """True when ``path`` is a directory with a swarmshape manifest."""
    p = Path(path)
    return p.is_dir() and _manifest_files(p) is not None


def _refusal(out: Path, where: str) -> str | None:
    """Why ``out`` may not be replaced, or ``None`` when it may."""
    if out.is_symlink():
        return f"{where}: {out} is a symbolic link; give the directory itself"
    if not out.exists():
        return None
    if not out.is_dir():
        return f"{where}: {out} exists and is a file"
    try:
        entries = set(os.listdir(out))
    except OSError as exc:
        return f"{where}: {out} cannot be read ({exc.strerror})"
    if not entries:
        return None
    owned = _manifest_files(out)
    if owned is None:
        return f"{where}: {out} is not empty and not a swarmshape run directory (no {MANIFEST})"
    foreign = sorted(entries - owned)
    if foreign:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
        return f"{where}: {out} holds files swarmshape did not write ({shown}); move them or choose another directory"
    return None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _is_stale(path: Path) -> bool:
    m = _STAGING_RE.match(path.name)
    if m is None or not (path / STAGING_MARKER).is_file():
        return False
    try:
        info = json.loads((path / STAGING_MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(info, dict):
        return False
    created = info.get("created")
    if isinstance(created, int | float) and time.time() - created > STALE_AFTER_S:
        return True
    return info.get("host") == socket.gethostname() and not _pid_alive(int(m.group(2)))


def _remove_owned(path: Path) -> bool:
    """Delete the owned names inside ``path``, then ``path`` itself if that emptied it."""
    for name in OWNED_NAMES:
        try:
            (path / name).unlink()
        except FileNotFoundError:
            continue
        except IsADirectoryError:
            continue
    try:
        path.rmdir()
    except OSError:
        return False
    return True


def clean_stale_staging(parent: Path) -> int:
    """Remove killed runs' staging directories in ``parent``; returns how many were removed."""
    removed = 0
    try:
        candidates = [p for p in parent.iterdir() if p.name.startswith(".") and p.is_dir()]
    except OSError:
        return 0
    for p in candidates:
        if not p.is_symlink() and _is_stale(p) and _remove_owned(p):
            removed += 1
    return removed


#: Writers with a staging directory, so a termination signal can remove them.
_OPEN_WRITERS: set[RunDirWriter] = set()


def abort_open_writers() -> None:
    """Remove the staging directory of every open writer (for signal handlers)."""
    for writer in list(_OPEN_WRITERS):
        writer.abort()


class RunDirWriter:
    """Stage a run directory next to ``out`` and swap it into place.

    Parameters
    ----------
    out
        The run directory to write.
    where
        The option or field named in error lines (``--out``).
    """

    def __init__(self, out: str | Path, where: str = "--out"):
        self.out = Path(out)
        self.where = where
        self.staging: Path | None = None

    def _mark(self, path: Path) -> None:
        info = {"pid": os.getpid(), "host": socket.gethostname(), "created": time.time()}
        (path / STAGING_MARKER).write_text(json.dumps(info), encoding="utf-8")

    def open(self) -> Path:
        """Check the target and create the staging directory; returns it.

        Raises
        ------
        ScenarioError
            One line when the target may not be replaced or its parent cannot
            be written.
        """
        reason = _refusal(self.out, self.where)
        if reason:
            raise ScenarioError(reason)
        parent = self.out.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            clean_stale_staging(parent)
            self.staging = Path(
                tempfile.mkdtemp(prefix=f".{safe_name(self.out.name)}.tmp-{os.getpid()}-", dir=parent)
            )
            self._mark(self.staging)
            _OPEN_WRITERS.add(self)
        except OSError as exc:
            self.abort()
            raise ScenarioError(
                f"{self.where}: cannot write in {parent} ({exc.strerror or type(exc).__name__})"
            ) from None
        return self.staging

    def abort(self) -> None:
        """Remove the staging directory (what was written there is swarmshape's own)."""
        if self.staging is not None and self.staging.exists():
            _remove_owned(self.staging)
        self.staging = None
        _OPEN_WRITERS.discard(self)

    def commit(self) -> Path:
        """Write the manifest and put the staged directory in place of ``out``."""
        if self.staging is None:
            raise RuntimeError("RunDirWriter.commit() before open()")
        staging = self.staging
        reason = _refusal(self.out, self.where)  # the target may have changed during the run
        if reason:
            raise ScenarioError(reason)
        files = sorted(p.name for p in staging.iterdir() if p.name in OWNED_NAMES and p.name != STAGING_MARKER)
        (staging / MANIFEST).write_text(_manifest_text(files), encoding="utf-8")
        (staging / STAGING_MARKER).unlink()
        os.chmod(staging, 0o777 & ~_umask())
        try:
            self._swap(staging)
        except OSError as exc:
            raise ScenarioError(
                f"{self.where}: cannot put the run in place at {self.out} ({exc.strerror or type(exc).__name__})"
            ) from None
        self.staging = None
        _OPEN_WRITERS.discard(self)
        return self.out

    def _swap(self, staging: Path) -> None:
        if not self.out.exists():
            os.rename(staging, self.out)
            return
        old = Path(tempfile.mkdtemp(prefix=f".{safe_name(self.out.name)}.old-{os.getpid()}-", dir=self.out.parent))
        os.rename(self.out, old / "run")
        os.rename(staging, self.out)
        _remove_owned(old / "run")
        try:
            old.rmdir()
        except OSError:
            # a file appeared in the old run while this one was written: keep it, marked for review
            self._mark(old)


def add_to_run(run_dir: str | Path, name: str, write, where: str = "RUN_DIR") -> Path:
    """Add the owned file ``name`` to an existing run directory: ``write(path)`` fills a temporary file,
    which is renamed into place and listed in the manifest.

    Refused with one line when ``run_dir`` is not a run directory, or when
    ``name`` is there already but is not the run's own (a user's file is
    never replaced). Nothing is left behind when ``write`` fails.
    """
    d = Path(run_dir)
    owned = _manifest_files(d) if d.is_dir() and not d.is_symlink() else None
    if owned is None:
        raise ScenarioError(f"{where}: {d} is not a swarmshape run directory (no {MANIFEST})")
    if name not in OWNED_NAMES:
        raise ValueError(f"{name!r} is not a name swarmshape writes into run directories")
    target = d / name
    if (target.exists() or target.is_symlink()) and name not in owned:
        raise ScenarioError(f"{where}: {target} exists and is not this run's; move it first")
    stem, dot, ext = name.rpartition(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".tmp{dot}{ext}", dir=d)  # writers go by the extension
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    fd, mtmp = tempfile.mkstemp(prefix=f"{MANIFEST}.", suffix=".tmp", dir=d)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(_manifest_text(sorted((owned - {MANIFEST}) | {name})))
    os.chmod(mtmp, 0o666 & ~_umask())
    os.replace(mtmp, d / MANIFEST)
    return target


def _manifest_text(files: list[str]) -> str:
    """The manifest naming ``files`` (the run directory's own)."""
    return json.dumps({"swarmshape": _version(), "files": files}, indent=2) + "\n"


def _version() -> str:
    from . import __version__

    return __version__

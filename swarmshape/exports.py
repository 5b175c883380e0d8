"""``swarmshape export RUN_DIR --mp4 --mcap``: a run directory's replay as a video and as an MCAP file.

Both are added to the run directory as files it owns (``replay.mp4``,
``replay.mcap``; :func:`~swarmshape.rundir.add_to_run`): written to a
temporary file, renamed into place and listed in the manifest, so a later
run into the same directory replaces them and no user's file is ever
overwritten.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from .errors import ScenarioError
from .rundir import add_to_run, is_run_directory

__all__ = ["cmd_export", "cmd_view", "write_view", "EXTRA"]

#: The extra that installs the exporters' libraries.
EXTRA = "export"
#: Modules each export needs.
NEEDS = {"--mp4": ("imageio_ffmpeg", "matplotlib"), "--mcap": ("mcap", "mcap_protobuf", "foxglove_schemas_protobuf")}
#: Most frames per second of an MP4.
MAX_FPS = 120


def _need(option: str) -> None:
    missing = [m for m in NEEDS[option] if importlib.util.find_spec(m) is None]
    if missing:
        raise ScenarioError(f"{option}: needs {', '.join(missing)} (pip install \"swarmshape[{EXTRA}]\")")


def _read_run(run_dir: Path):
    """The run directory's :class:`~swarmshape.record.RunResult`; a damaged file is one line naming the directory."""
    import zipfile

    from .record import load_run

    try:
        return load_run(run_dir)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        first = str(err).splitlines()[0] if str(err) else ""
        raise ScenarioError(f"RUN_DIR: {run_dir} cannot be read ({type(err).__name__}: {first})") from None


def cmd_export(args) -> int:
    """Write the exports asked for into ``args.run_dir``; one line per file written."""

    if not (args.mp4 or args.mcap):
        raise ScenarioError("export: give --mp4, --mcap or both")
    if not 1 <= args.fps <= MAX_FPS:
        raise ScenarioError(f"--fps: must be in 1..{MAX_FPS}, got {args.fps}")
    run_dir = Path(args.run_dir)
    if not is_run_directory(run_dir):
        raise ScenarioError(f"RUN_DIR: {run_dir} is not a swarmshape run directory")
    for option, wanted in (("--mp4", args.mp4), ("--mcap", args.mcap)):
        if wanted:
            _need(option)
    result = _read_run(run_dir)
    if args.mp4:
        from .viz.animation import write_mp4

        frames = {}
        _add(run_dir, "replay.mp4", lambda p: frames.update(n=write_mp4(result, p, fps=args.fps)))
        print(f"swarmshape export: {run_dir / 'replay.mp4'} ({frames['n']} frames at {args.fps} fps)")
    if args.mcap:
        from .viz.mcap import write_mcap

        counts = {}
        _add(run_dir, "replay.mcap", lambda p: counts.update(write_mcap(result, p)))
        print(f"swarmshape export: {run_dir / 'replay.mcap'} ({sum(counts.values())} messages on "
              f"{len(counts)} topics)")
    return 0


def _add(run_dir: Path, name: str, write) -> None:
    """:func:`add_to_run`; a writer's I/O failure (disk full, ffmpeg gone) is one line naming the file."""
    try:
        add_to_run(run_dir, name, write)
    except OSError as err:
        raise ScenarioError(f"RUN_DIR: cannot write {run_dir / name} ({type(err).__name__}: "
                            f"{str(err).splitlines()[0] if str(err) else err.errno})") from None


def write_view(run_dir: Path, open_browser: bool) -> Path:
    """Write ``replay.html`` into ``run_dir`` (a run directory) and open it in the browser unless told not to."""
    from .viz.replay import write_replay_html

    if not is_run_directory(run_dir):
        raise ScenarioError(f"RUN_DIR: {run_dir} is not a swarmshape run directory")
    result = _read_run(run_dir)
    size = {}
    _add(run_dir, "replay.html", lambda p: size.update(n=write_replay_html(result, p)))
    page = run_dir / "replay.html"
    print(f"swarmshape view: {page} ({size['n'] / 1e6:.1f} MB, works offline)")
    if open_browser:
        import webbrowser

        if not webbrowser.open(page.resolve().as_uri()):
            print("swarmshape view: no browser to open here; open the file above in one")
    return page


def cmd_view(args) -> int:
    """``swarmshape view RUN_DIR [--no-open]``."""
    write_view(Path(args.run_dir), open_browser=not args.no_open)
    return 0

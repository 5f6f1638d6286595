"""`socs replay`: a run's summary, pictures, video, repair and verification from its
MCAP log."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from socs_mj.cli.errors import InputError
from socs_mj.cli.outputs import output_file, written_atomically

OUTPUTS = (  # option, its default file name inside a folder
    ("plot", "run.png"),
    ("timeseries", "timeseries.png"),
    ("video", "run.mp4"),
    ("repair", "repaired.mcap"),
)


def cmd_replay(args) -> int:
    """Any unreadable log is bad input: one line and exit 2, not a traceback. Every
    output path is checked before the log is read."""
    from socs_mj.io.log import LogError

    if not args.fps > 0:
        raise InputError("socs replay: --fps: must be > 0")
    targets = {
        option: output_file(getattr(args, option), f"socs replay: --{option}", default)
        for option, default in OUTPUTS
        if getattr(args, option) is not None
    }
    try:
        return _replay(args, targets)
    except LogError as error:
        raise InputError(f"socs replay: {error}") from None


def _replay(args, targets: dict[str, Path]) -> int:
    """The `socs replay` command on a log that holds at least one tick."""
    from socs_mj.io.log import read_log
    from socs_mj.io.replay import log_summary

    log = read_log(args.log)
    _report_damage(log, args.log)
    result = log_summary(log)
    status = 1 if log.corrupt else 0
    for option, target in targets.items():
        status = max(status, _write_output(option, target, log, args))
    if args.verify:
        status = max(status, _verify(log))
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(key) for key in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return status


def _report_damage(log, path) -> None:
    """One line on a log that ends early: cut short (a killed run) or corrupt."""
    if log.complete and not log.corrupt:
        return
    last = f"{log.times[-1]:.1f}" if log.ticks else "0"
    if log.corrupt:
        line = (
            f"is corrupt after t = {last} s ({log.error}); replaying the {log.ticks} ticks before"
        )
    else:
        why = log.error or "no index"
        line = f"was cut short ({why}); salvaged {log.ticks} ticks up to t = {last} s"
    print(f"socs replay: {path} {line}", file=sys.stderr)


def _write_output(option: str, target: Path, log, args) -> int:
    """Write one of --plot, --timeseries, --video, --repair; its exit status."""
    default = dict(OUTPUTS)[option]
    if option == "video":
        return _write_video(target, log, args.fps)
    with written_atomically(target, default) as path:
        if option == "plot":
            from socs_mj.analysis.plots import RunPicture, draw_run
            from socs_mj.io.replay import replayed_run

            draw_run(RunPicture.of_run(replayed_run(log)), path)
        elif option == "timeseries":
            from socs_mj.analysis.plots import draw_timeseries

            draw_timeseries(log, path)
        else:
            from socs_mj.io.log import salvage

            kept = salvage(args.log, path)
    if option == "repair":
        print(f"socs replay: wrote {target} ({kept} messages)", file=sys.stderr)
    return 0


def _write_video(target: Path, log, fps: float) -> int:
    """--video: 1 if this machine cannot render offscreen."""
    from socs_mj.io.render import RenderUnavailable, render_video

    try:
        with written_atomically(target, "run.mp4") as path:
            stats = render_video(log, path, fps=fps)
    except RenderUnavailable as err:
        print(f"socs replay: --video: {err}", file=sys.stderr)
        return 1
    print(
        f"socs replay: wrote {target}: {stats['frames']} frames in {stats['wall_s']:.1f} s "
        f"({stats['frames_per_s']:.0f} frames/s)",
        file=sys.stderr,
    )
    return 0


def _verify(log) -> int:
    """--verify: re-simulate and compare; 1 if the trajectory differs."""
    from socs_mj.io.replay import verify

    same, why = verify(log)
    print(f"socs replay: verify {'passed' if same else 'FAILED'}: {why}", file=sys.stderr)
    return 0 if same else 1

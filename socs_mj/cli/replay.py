"""`socs replay`: a run's summary, pictures, video, repair and verification from its
MCAP log."""

from __future__ import annotations

import json
import sys

from socs_mj.cli.errors import InputError


def cmd_replay(args) -> int:
    """Any unreadable log is bad input: one line and exit 2, not a traceback."""
    from socs_mj.io.log import LogError

    if not args.fps > 0:
        raise InputError("socs replay: --fps: must be > 0")
    try:
        return _replay(args)
    except LogError as error:
        raise InputError(f"socs replay: {error}") from None


def _replay(args) -> int:
    """The `socs replay` command on a readable log."""
    from socs_mj.analysis.plots import RunPicture, draw_run, draw_timeseries
    from socs_mj.io.log import read_log, salvage
    from socs_mj.io.replay import log_summary, replayed_run, verify

    log = read_log(args.log)
    if not log.complete:
        last = f"{log.times[-1]:.1f}" if log.ticks else "0"
        print(
            f"socs replay: {args.log} was cut short ({log.error or 'no index'}); salvaged "
            f"{log.ticks} ticks up to t = {last} s",
            file=sys.stderr,
        )
    result = log_summary(log)
    if args.repair:
        kept = salvage(args.log, args.repair)
        print(f"socs replay: wrote {args.repair} ({kept} messages)", file=sys.stderr)
    if args.plot:
        draw_run(RunPicture.of_run(replayed_run(log)), args.plot)
    if args.timeseries:
        draw_timeseries(log, args.timeseries)
    if args.video:
        from socs_mj.io.render import RenderUnavailable, render_video

        try:
            stats = render_video(log, args.video, fps=args.fps)
        except RenderUnavailable as err:
            print(f"socs replay: --video: {err}", file=sys.stderr)
            return 1
        print(
            f"socs replay: wrote {args.video}: {stats['frames']} frames in {stats['wall_s']:.1f} s "
            f"({stats['frames_per_s']:.0f} frames/s)",
            file=sys.stderr,
        )
    status = 0
    if args.verify:
        same, why = verify(log)
        print(f"socs replay: verify {'passed' if same else 'FAILED'}: {why}", file=sys.stderr)
        status = 0 if same else 1
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(key) for key in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return status

"""``replay BAG [BAG ...] --out DIR``: evaluate recorded runs offline exactly as the node does.

Exit status: 0 done; 2 bad input (one line ``replay: error: ...`` on stderr, nothing left in
DIR); 1 a system error while writing (same message form, nothing left); 130 interrupted.
See docs/replay.md.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..inputs import NS, Channel, build_evaluator
from ..model.params import ConfigError
from ..settings import MonitorSettings, load_params_file
from .bagwriter import ResultsBag
from .outputs import BAG_NAME, SUMMARY_NAME, OutputDir, write_json
from .progress import Progress
from .reader import DEFAULT_TOPICS, BagSet, ReplayError
from .stage import STATUSES, input_chunks, row_inputs
from .writer import Figures, RowWriter, RowWriterProcess


def default_params_file() -> Path:
    from ..presets import config_dir

    try:
        return config_dir() / "monitor.yaml"
    except ConfigError as exc:
        raise ReplayError(str(exc)) from None


@dataclass
class Options:
    bags: Sequence[Path]
    out: Path
    params_file: Path | None = None
    start_s: float | None = None
    stop_s: float | None = None
    overwrite: bool = False
    topics: dict[Channel, str] = field(default_factory=lambda: dict(DEFAULT_TOPICS))
    plots: bool = True
    batch_size: int = 50_000
    progress: bool = True
    #: write the CSV and figures in a second process (None: for inputs of at least
    #: WRITER_PROCESS_FROM messages)
    writer_process: bool | None = None


#: input messages from which a second process writes the CSV and the figures (its start-up
#: costs about half a second of the other core)
WRITER_PROCESS_FROM = 200_000


def load_settings(path: Path) -> MonitorSettings:
    try:
        return MonitorSettings.from_parameters(load_params_file(path))
    except ConfigError as exc:
        text = str(exc)
        raise ReplayError(text if str(path) in text else f"{path}: {text}") from None


def run(options: Options, *, _hook: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The whole tool: returns the summary. ReplayError on bad input; DIR is written only
    when everything succeeded. ``_hook(stage)`` is for tests (to fail a run midway)."""
    from .run import Replay
    from .summary import build_summary

    params_file = options.params_file or default_params_file()
    settings = load_settings(params_file)
    output = OutputDir(options.out, options.overwrite)  # refuses an existing DIR early
    with BagSet(options.bags, options.topics) as bags:
        start = stop = None
        if options.start_s is not None or options.stop_s is not None:
            base = bags.start_ns
            if options.start_s is not None:
                start = base + round(options.start_s * NS)
            if options.stop_s is not None:
                stop = base + round(options.stop_s * NS)
            if start is not None and stop is not None and stop <= start:
                raise ReplayError("--stop must be after --start")
        title = " + ".join(p.name for p in bags.paths)
        progress = Progress(bags.message_count) if options.progress else None
        with output as tmp:
            figures = Figures(title, settings.as_parameters()) if options.plots else None
            separate = options.writer_process
            if separate is None:
                separate = bags.message_count >= WRITER_PROCESS_FROM
            # the writing process starts now, and imports while the bags are read here
            rows: RowWriter | RowWriterProcess
            rows = (
                RowWriterProcess(tmp, STATUSES, figures)
                if separate
                else RowWriter(tmp, STATUSES, figures)
            )
            try:
                columns = bags.read(start, stop)
                chunks = list(input_chunks(columns, settings, chunk_rows=options.batch_size))
                rows.inputs(row_inputs(chunks))  # formatted while the model works
                try:
                    evaluator = build_evaluator(settings)
                except (ConfigError, ValueError, OSError) as exc:
                    raise ReplayError(f"{params_file}: {exc}") from None
                if isinstance(rows, RowWriter):
                    rows.model = evaluator
                with ResultsBag(tmp / BAG_NAME) as bag:
                    replay = Replay(
                        settings,
                        bags,
                        rows,
                        bag,
                        evaluator,
                        progress=progress.update if progress else None,
                    )
                    try:
                        result = replay.run(chunks)
                    finally:
                        if progress:
                            progress.close()
                    read = sum(result.messages.values())
                    if start is None and stop is None and read != bags.message_count:
                        raise ReplayError(
                            f"{', '.join(str(p) for p in bags.paths)}: read {read} messages "
                            f"on the input topics where the bag's index lists "
                            f"{bags.message_count}: the bag is corrupt or truncated"
                        )
                if _hook:
                    _hook("written")
                summary = build_summary(
                    result,
                    bags.paths,
                    params_file,
                    bags.topics,
                    (options.start_s, options.stop_s),
                )
                write_json(tmp / SUMMARY_NAME, summary)
                rows.wait()  # for the CSV and the figures
            finally:
                rows.close()
            if _hook:
                _hook("complete")
    return summary


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="replay",
        description=(
            "Replay recorded runs (rosbag2 directories in sqlite3 or MCAP storage, or .mcap "
            "files) through the corrugation monitor's evaluation, exactly as the node does. "
            "Writes predictions.csv, a results bag, summary.json and plots into DIR."
        ),
    )
    p.add_argument("bags", nargs="+", type=Path, metavar="BAG", help="input bags, merged in time")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument(
        "--params-file",
        type=Path,
        metavar="FILE",
        help="the node's ROS parameter file (default: the installed config/monitor.yaml)",
    )
    p.add_argument(
        "--start",
        type=float,
        metavar="T",
        help="start T s after the start of the recording (its earliest message)",
    )
    p.add_argument(
        "--stop",
        type=float,
        metavar="T",
        help="stop T s after the start of the recording (its earliest message)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing DIR")
    for channel, topic in DEFAULT_TOPICS.items():
        flag = channel.value.replace("_", "-")
        p.add_argument(
            f"--{flag}-topic",
            default=topic,
            metavar="TOPIC",
            help=f"topic of the {channel.value.replace('_', ' ')} input (default {topic})",
        )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--batch-size", type=int, default=50_000, help=argparse.SUPPRESS)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    topics = {
        Channel.SPEED: args.speed_topic,
        Channel.BRAKING: args.braking_topic,
        Channel.AXLE_LOAD: args.axle_load_topic,
    }
    options = Options(
        bags=args.bags,
        out=args.out,
        params_file=args.params_file,
        start_s=args.start,
        stop_s=args.stop,
        overwrite=args.overwrite,
        topics=topics,
        plots=not args.no_plots,
        batch_size=max(1, args.batch_size),
    )
    try:
        summary = run(options)
    except ReplayError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("replay: interrupted; nothing written", file=sys.stderr)
        return 130
    except OSError as exc:  # e.g. the disk filled up while writing: nothing was moved in place
        print(f"replay: error: {exc}", file=sys.stderr)
        return 1
    print(
        f"replay: {summary['input_messages']} messages, {summary['predictions']} predictions, "
        f"{summary['distance_m'] / 1000:.2f} km -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

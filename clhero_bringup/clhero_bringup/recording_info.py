"""recording_info: what a recording holds, as `ros2 bag info` shows it (for installs without ros2cli).

    ros2 run clhero_bringup recording_info output/walk_report/walk.mcap
    ros2 run clhero_bringup recording_info run.mcap --gaps      # every silence of every topic
    ros2 run clhero_bringup recording_info run.mcap --repair    # a cut file written whole again

Prints the file, its size, duration, start and end (wall clock), messages, whether it was closed
(a recorder that was killed leaves a file without summary: read here up to its last whole chunk;
--repair writes it again with summary and indexes, for every other tool), the configuration
metadata, and per topic: type, messages, rate, the largest gap and how many gaps are longer than
five median periods. Exit status 2 for a file that is not a recording.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Optional

from clhero_core.recording.reader import GAP_FACTOR, Recording, read_recording, repair

#: Metadata keys shown (the parameters are too many to print: --metadata shows them all).
SHOWN_METADATA = ("profile", "software", "host", "started_wall_time", "time_base")


def _wall(nanoseconds: int) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(nanoseconds * 1e-9)) + f".{nanoseconds % 10**9 // 10**6:03d}"


def describe(recording: Recording, size_bytes: int, gaps: bool = False, metadata: bool = False) -> str:
    """The report, as text."""
    lines = [f"Files:             {recording.path.name}",
             f"Bag size:          {size_bytes / 1e6:.2f} MB",
             f"Storage id:        mcap ({recording.profile or 'no'} profile, written by {recording.library or '?'})",
             f"Duration:          {recording.duration_s:.3f} s",
             f"Start:             {_wall(recording.start_ns)}" if recording.messages else "Start:             -",
             f"End:               {_wall(recording.end_ns)}" if recording.messages else "End:               -",
             f"Messages:          {len(recording.messages)}",
             "State:             " + ("complete (closed by its recorder)" if recording.complete else
                                      f"not closed: read up to its last whole chunk ({recording.stopped_at or 'end'})"
                                      "; --repair makes it whole for other tools")]
    lost = recording.lost_messages()
    if lost:
        lines.append("Lost in the file:  " + ", ".join(f"{topic} {count}" for topic, count in sorted(lost.items())))
    information = recording.metadata.get("clhero.recording", {})
    for key in SHOWN_METADATA:
        if information.get(key):
            lines.append(f"{key + ':':<19}{information[key]}")
    parameter_records = sorted(name for name in recording.metadata if name.startswith("clhero.parameters"))
    lines.append(f"Parameters:        of {len(parameter_records)} nodes"
                 + (f" ({', '.join(name.split('/', 1)[-1] for name in parameter_records)})" if parameter_records else ""))
    if metadata:
        for name in sorted(recording.metadata):
            if name == "rosbag2":
                continue
            lines.append(f"  [{name}]")
            lines += [f"    {key}: {value}" for key, value in sorted(recording.metadata[name].items())]
    width = max((len(name) for name in recording.topics), default=5)
    type_width = max((len(info.type_name) for info in recording.topics.values()), default=4)
    lines.append(f"Topic information: {'topic':<{width}}  {'type':<{type_width}}  {'count':>7}  {'rate':>9}  "
                 f"{'largest gap':>11}  gaps > {GAP_FACTOR:g} periods")
    for name in sorted(recording.topics):
        info = recording.topics[name]
        found = info.gaps()
        lines.append(f"                   {name:<{width}}  {info.type_name:<{type_width}}  {info.count:>7}  "
                     f"{info.rate_hz:>6.1f} Hz  {info.largest_gap_s:>9.3f} s  {len(found)}")
        if gaps:
            lines += [f"                     silent {length:.3f} s from {start:.3f} s" for start, length in found]
    return "\n".join(lines)


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="recording_info", description=__doc__.split("\n")[0])
    parser.add_argument("recording", type=Path, help="an MCAP recording")
    parser.add_argument("--gaps", action="store_true", help="list every gap of every topic")
    parser.add_argument("--metadata", action="store_true", help="print every metadata record (parameters too)")
    parser.add_argument("--repair", action="store_true",
                        help="write a recording that was not closed again, whole (in place, atomically)")
    options = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if options.repair:
            recording = repair(options.recording)
            print(f"recording_info: {options.recording} written whole ({len(recording.messages)} messages)")
        recording = read_recording(options.recording)
    except OSError as error:
        print(f"recording_info: {error}", file=sys.stderr)
        sys.exit(2)
    if not recording.profile and not recording.messages and not recording.topics:
        print(f"recording_info: {options.recording} is not an MCAP recording ({recording.stopped_at or 'empty'})",
              file=sys.stderr)
        sys.exit(2)
    print(describe(recording, options.recording.stat().st_size, options.gaps, options.metadata))


if __name__ == "__main__":
    main()

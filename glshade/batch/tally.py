"""What a batch counts and shows: the Summary, the tally of frames, the progress line."""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .manifest import Job

ERRORS_KEPT = 5  # failures the command's summary lists (the journal has every one)


@dataclass
class Summary:
    """What a batch run did: counts of frames, failed jobs, time and workers.

    Attributes
    ----------
    frames : int
        Frames in the shard.
    done : int
        Frames rendered (and written) by this run.
    skipped : int
        Frames whose outputs were already on disk (``resume``).
    failed_frames : int
        Frames recorded as failed.
    failed_jobs : set of str
        Ids of jobs that are not valid, had a failed frame or whose BOP scene files could
        not be merged.
    seconds : float
        The run's wall time.
    interrupted : bool
        Whether the run was interrupted (SIGINT or SIGTERM; Ctrl-C under Ray).
    workers_died : int
        Workers that died: ended with a nonzero exit status or with frames in hand (a
        Ray actor: lost).
    workers : list of (int, float, float)
        Per worker that finished: its pid, its resident MiB after its first chunk and at
        the end.
    first_done, last_done : float or None
        ``time.perf_counter()`` of the first and the last finished frame (under Ray,
        the first is its chunk's start).
    done_at_first : int
        Frames of the first delivery of results left out of ``steady_fps`` (a worker
        process's first frame; none of a Ray chunk, dated from its start).
    errors : list of (str, str)
        The first ERRORS_KEPT failures, as (what failed, why): for the command's summary;
        the journal has them all.
    """

    frames: int = 0
    done: int = 0
    skipped: int = 0
    failed_frames: int = 0
    failed_jobs: set[str] = field(default_factory=set)
    seconds: float = 0.0
    interrupted: bool = False
    workers_died: int = 0
    workers: list[tuple[int, float, float]] = field(default_factory=list)
    first_done: float | None = None  # perf_counter of the first and last finished frame
    last_done: float | None = None
    done_at_first: int = 0  # frames counted in the first delivery (a Ray chunk: all)
    errors: list[tuple[str, str]] = field(default_factory=list)

    def note_error(self, what: str, why: str) -> None:
        """Keep a failure for the summary (the first ERRORS_KEPT of them).

        Parameters
        ----------
        what : str
            The job and views that failed.
        why : str
            The reason.
        """
        if len(self.errors) < ERRORS_KEPT:
            self.errors.append((what, why))

    @property
    def missing(self) -> int:
        """Frames of the shard neither finished, skipped nor recorded as failed."""
        return self.frames - self.done - self.skipped - self.failed_frames

    @property
    def exit_status(self) -> int:
        """130 interrupted, 1 any failed or missing frame (or failed job), else 0."""
        if self.interrupted:
            return 130
        return 1 if self.failed_jobs or self.failed_frames or self.missing else 0

    @property
    def steady_fps(self) -> float:
        """Frames per second with the workers' start-up left out: the frames finished
        after ``done_at_first`` over the time from ``first_done`` to ``last_done``
        (``Tally.messages`` sets both); NaN with no such frames or time."""
        if self.first_done is None or self.last_done is None:
            return float("nan")
        later, seconds = self.done - self.done_at_first, self.last_done - self.first_done
        return later / seconds if later > 0 and seconds > 0 else float("nan")


@dataclass
class Chunk:
    """Consecutive views of one job, and how many workers died holding them.

    Attributes
    ----------
    j : int
        The job's index in the manifest's valid jobs.
    views : list of int
        The views, in order.
    attempts : int
        Workers that died holding this chunk.
    """

    j: int
    views: list[int]
    attempts: int = 0


class Progress:
    """One line on stderr, cut to the terminal's width (never wrapping).

    Parameters
    ----------
    total : int
        The frames to come.
    enabled : bool
        Whether to draw at all (default, in run_batch: when stderr is a terminal).
    """

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.t0 = time.perf_counter()
        self.last = 0.0

    def update(self, s: Summary, force: bool = False) -> None:
        """Redraw the line: a bar, frames finished of the total, frames/s, ETA, failures.

        Parameters
        ----------
        s : Summary
            The counts to show.
        force : bool
            Redraw even within half a second of the last time.
        """
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.5):
            return
        self.last = now
        n = s.done + s.failed_frames
        fps = s.done / max(now - self.t0, 1e-9)
        eta = (self.total - n) / fps if fps > 0 else float("inf")
        text = f" {n}/{self.total} {fps:.1f} frames/s ETA {eta:.0f} s failed {s.failed_frames}"
        width = shutil.get_terminal_size((80, 24)).columns - 1
        bar = max(width - len(text) - 2, 0)
        filled = int(bar * n / max(self.total, 1))
        line = (f"[{'#' * filled}{'-' * (bar - filled)}]" if bar >= 5 else "") + text
        sys.stderr.write("\r" + line[:width].ljust(width))
        sys.stderr.flush()

    def finish(self, s: Summary) -> None:
        """Draw the line a last time and end it with a newline (when enabled).

        Parameters
        ----------
        s : Summary
        """
        self.update(s, force=True)
        if self.enabled:
            sys.stderr.write("\n")


class Tally:
    """Counts finished and failed frames into the Summary and records them.

    Parameters
    ----------
    jobs : list of Job
        The manifest's valid jobs, indexed as chunks and messages index them.
    summary : Summary
        Updated in place.
    record : callable
        Takes one journal record (a dict), e.g. ``Journal.write``.
    progress : Progress
        Updated after each frame.
    """

    def __init__(
        self,
        jobs: list[Job],
        summary: Summary,
        record: Callable[[dict[str, Any]], None],
        progress: Progress,
    ) -> None:
        self.jobs, self.summary, self.record, self.progress = jobs, summary, record, progress

    def done(self, j: int, v: int, paths: list[str], seconds: float) -> None:
        """Record a finished frame and count it.

        Parameters
        ----------
        j : int
            The job's index.
        v : int
            The view.
        paths : list of str
            The files written.
        seconds : float
            The frame's render time (recorded as ``render_ms``).
        """
        s = self.summary
        self.record(
            {
                "id": self.jobs[j].id,
                "view": v,
                "status": "done",
                "outputs": paths,
                "render_ms": round(seconds * 1e3, 3),
                "job": self.jobs[j].digest,
            }
        )
        s.done += 1
        s.last_done = time.perf_counter()
        if s.first_done is None:
            s.first_done = s.last_done
        self.progress.update(s)

    def failed(self, j: int, views: list[int], reason: str) -> None:
        """Record failed frames and count them; their job counts as failed.

        Parameters
        ----------
        j : int
            The job's index.
        views : list of int
            The views that failed.
        reason : str
            The error, recorded as the record's ``error``.
        """
        self.record({"id": self.jobs[j].id, "views": views, "status": "failed", "error": reason})
        shown = ", ".join(map(str, views[:5])) + (", ..." if len(views) > 5 else "")
        self.summary.note_error(f"job {self.jobs[j].id} view(s) {shown}", reason)
        self.summary.failed_frames += len(views)
        self.summary.failed_jobs.add(self.jobs[j].id)
        self.progress.update(self.summary)

    def message(self, msg: tuple[Any, ...]) -> None:
        """Count a worker's message: ``done`` or, for any other kind, ``failed``.

        Parameters
        ----------
        msg : tuple
            ``("done", chunk, j, view, paths, seconds)`` or ``("failed", chunk, j, views,
            reason)``; the chunk id is not used.
        """
        self.messages([msg])

    def messages(self, msgs: list[tuple[Any, ...]], seconds: float | None = None) -> None:
        """Count messages that arrived together, as ``message`` does each.

        The first delivery with a finished frame starts ``Summary.steady_fps``'s clock:
        one frame from a worker process is left out of it; a Ray chunk, whose results
        all arrive at its end, is counted from when its actor began it (``seconds``
        before now), since timing its frames by their arrival gave 75709 frames/s.

        Parameters
        ----------
        msgs : list of tuple
            Messages as ``message`` takes them.
        seconds : float, optional
            How long the sender took over them (a Ray chunk's render and write time).
        """
        s = self.summary
        first = s.first_done is None
        for msg in msgs:
            if msg[0] == "done":
                self.done(*msg[2:])
            else:
                self.failed(*msg[2:])
        if first and s.first_done is not None:
            if seconds is None:
                s.done_at_first = s.done
            else:
                s.first_done, s.done_at_first = s.first_done - seconds, 0

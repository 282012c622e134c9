"""Headless batch rendering: `glshade batch JOBS`.

A manifest (JSON Lines, one job an object a line; or TOML with [[job]] tables) lists jobs;
each names a scene (a mesh or scene file, a seed .mat, "demo", or posed objects),
overrides, lights of three types, a camera or a camera set (look-at, OpenCV, GL pose,
orbits), render options, an output pattern and formats, or the BOP layout. Jobs expand,
lazily, to frames (one per view); frames go, in chunks of one job's consecutive views, to
supervised worker processes that each hold one GL context and keep meshes uploaded
across views and jobs.

- ``manifest``: reading, the strict job schema (``schema``), frames and output paths
- ``worker``: scenes, cameras, rendering a chunk, writing a frame; the worker process
- ``engines``: supervised worker processes, or Ray actors
- ``journal``: the append-only, locked results file
- ``tally``: the summary, the count of frames, the progress line
- ``run``: run_batch, dry_run, status and the command's main
"""

from .journal import Journal, JournalError, JournalLocked, JournalWarning, read_journal
from .manifest import FORMATS, Job, JobSpec, expand, iter_frames, parse_job, read_manifest
from .run import (
    OutputsLocked,
    dry_run,
    frame_done,
    locked_outputs,
    main,
    output_decodes,
    output_folders,
    output_whole,
    run_batch,
    status,
)
from .tally import Summary
from .worker import (
    frame_scene,
    job_scene,
    load_job,
    resident_mb,
    view_camera,
    write_outputs,
    write_png16,
)

__all__ = [
    "OutputsLocked",
    "frame_done",
    "output_decodes",
    "output_whole",
    "locked_outputs",
    "output_folders",
    "FORMATS",
    "Job",
    "JobSpec",
    "Journal",
    "JournalError",
    "JournalLocked",
    "JournalWarning",
    "Summary",
    "dry_run",
    "expand",
    "frame_scene",
    "iter_frames",
    "load_job",
    "job_scene",
    "main",
    "parse_job",
    "read_journal",
    "read_manifest",
    "resident_mb",
    "run_batch",
    "status",
    "view_camera",
    "write_outputs",
    "write_png16",
]

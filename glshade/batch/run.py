"""A batch run from end to end, its dry run and its status: what `glshade batch` calls."""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import time
import warnings
from collections.abc import Collection, Iterator, Sequence
from itertools import groupby
from pathlib import Path
from typing import Any

from ..image import is_temporary_name
from ..limits import Limits, open_image
from .engines import run_processes, run_ray
from .journal import Journal, JournalLocked, read_journal
from .manifest import (
    Job,
    check_outputs,
    confine_outputs,
    iter_frames,
    parse_job,
    read_manifest,
    shard_range,
)
from .tally import Chunk, Progress, Summary, Tally
from .worker import describe, merge_bop, merge_coco, write_bop_dataset


class OutputsLocked(JournalLocked):
    """Another batch still running writes into one of this run's output folders."""


def output_folders(jobs: Sequence[Job]) -> list[Path]:
    """The folders a run writes its frames into: each job's deepest folder that holds all
    its views (a BOP job's dataset folder).

    Parameters
    ----------
    jobs : sequence of Job

    Returns
    -------
    list of pathlib.Path
        Sorted, each once.
    """
    folders = set()
    for job in jobs:
        first, second = (Path(job.base(view)).parent for view in (0, 1))
        folder = Path(os.path.commonpath([first, second]))
        if job.bop is not None:
            folder = Path(job.root).parent
        elif job.layout == "coco":
            folder = Path(job.frame_dir(0))
        folders.add(folder)
    return sorted(folders)


OWNER = "user.glshade.batch"  # each output folder's extended attribute: its manifest


@contextlib.contextmanager
def locked_outputs(jobs: Sequence[Job], manifest: str | os.PathLike[str]) -> Iterator[None]:
    """Hold each output folder for the whole run, for this manifest alone: two manifests
    writing one folder at once overwrote each other's frames while both journals said
    done. The shards of one manifest (and its resumes) share its folders: a shared flock
    on the folder itself; the folder's extended attribute ``user.glshade.batch`` names the
    manifest, and another manifest's run is refused while any run holds the folder. No
    file is added to the folder. On a file system without extended attributes the
    folders are still shared, but another manifest is not told apart.

    A run that finds a folder held by no run (it gets the flock exclusively) first removes
    the temporary files earlier, killed runs left in it (``remove_stale_temporaries``).

    Parameters
    ----------
    jobs : sequence of Job
    manifest : str or os.PathLike
        The manifest the run reads.

    Yields
    ------
    None
        While every folder is held.

    Raises
    ------
    OutputsLocked
        Another manifest's batch still running holds one of them (naming it).
    """
    me = os.fsencode(Path(manifest).resolve())
    held: list[int] = []
    try:
        for folder in output_folders(jobs):
            folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(folder, os.O_RDONLY)
            held.append(fd)
            try:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # no run holds it: ours
                    _set_owner(folder, me)
                    with contextlib.suppress(OSError):  # a sweep never costs the lock
                        remove_stale_temporaries(folder)  # no live run's, held as we are
                except BlockingIOError:
                    pass  # runs hold it: this manifest's (its shards) may share it
                # shared, then the owner read again: a claim made while this run waited
                # (or while an exclusive lock turned shared, which flock does not do at
                # once) is seen here, so two manifests never both hold the folder
                fcntl.flock(fd, fcntl.LOCK_SH)
            except OSError as exc:  # a file system without flock on folders (NFS)
                warnings.warn(
                    f"output folder {folder}: not locked ({exc.strerror}); another "
                    "manifest writing it at the same time would not be refused",
                    stacklevel=3,
                )
                continue
            named = _owner(folder)
            if named is not None and named != me:
                raise OutputsLocked(
                    f"output folder {folder} is being written by another batch still "
                    f"running ({os.fsdecode(named)}); wait for it to finish, or give "
                    "this manifest other outputs"
                )
        yield
    finally:
        for fd in held:
            os.close(fd)


def remove_stale_temporaries(folder: Path) -> int:
    """Remove the temporary files killed runs left in an output folder and the folders
    below it: regular files named as ``atomic_write``'s temporaries
    (``glshade.image.is_temporary_name``: ``.NAME.EXT.xxxxxxxx.EXT``), nothing else.

    The caller holds ``folder`` exclusively, so no run of its own writes there. A folder
    above or below it that another run holds (its own flock) may be that run's output
    folder, with live temporaries: with one above, nothing is removed; one below is left
    as it is. Each folder below is held exclusively while it is swept. Symlinks are not
    followed.

    Parameters
    ----------
    folder : pathlib.Path

    Returns
    -------
    int
        The files removed.
    """
    folder = folder.resolve()
    if any(_held_by_a_run(above) for above in folder.parents):
        return 0
    removed, todo = 0, [os.fspath(folder)]
    while todo:
        path = todo.pop()
        fd = None
        try:
            if path != os.fspath(folder):  # below: held while it is swept
                fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            with os.scandir(path) as entries:
                for entry in entries:
                    if entry.is_dir(follow_symlinks=False):
                        todo.append(entry.path)
                    elif entry.is_file(follow_symlinks=False) and is_temporary_name(entry.name):
                        with contextlib.suppress(OSError):
                            os.unlink(entry.path)
                            removed += 1
        except OSError:  # held by another run (its files are live), or gone
            pass
        finally:
            if fd is not None:
                os.close(fd)
    return removed


def _held_by_a_run(folder: Path) -> bool:
    """Whether some open file description holds a flock on the folder (a run's, or this
    one's on a folder it locked before: whose sweep then already covered this one)."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)


def _owner(folder: Path) -> bytes | None:
    try:
        return os.getxattr(folder, OWNER)
    except OSError:  # none set, or no extended attributes here
        return None


def _set_owner(folder: Path, manifest: bytes) -> None:
    try:
        os.setxattr(folder, OWNER, manifest)
    except OSError:
        pass  # no extended attributes here: shared, not told apart


_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"  # a PNG's last chunk, whole


def output_whole(path: str | os.PathLike[str]) -> bool:
    """Whether an output file is there whole, from its size and its ends alone (no
    decoding): a PNG from its signature and its closing IEND chunk, an NPY from its
    header and the size its shape and type give; any other file from being non-empty.
    Zero-byte and torn files (a kill or a power loss mid-write) are not whole.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bool
    """
    import numpy as np

    path = Path(path)
    try:
        size = path.stat().st_size
        if size == 0:
            return False
        with open(path, "rb") as fh:
            if path.suffix == ".png":
                head = fh.read(8)
                fh.seek(max(size - len(_PNG_END), 0))
                return head == b"\x89PNG\r\n\x1a\n" and fh.read() == _PNG_END
            if path.suffix == ".npy":
                version = np.lib.format.read_magic(fh)
                readers = {
                    (1, 0): np.lib.format.read_array_header_1_0,
                    (2, 0): np.lib.format.read_array_header_2_0,
                }
                if version not in readers:
                    return True  # a later format: non-empty is all that is known
                shape, _, dtype = readers[version](fh)
                return fh.tell() + int(np.prod(shape)) * dtype.itemsize == size
    except (OSError, ValueError):
        return False
    return True


def changed_since(
    known: dict[tuple[Any, Any], Any], job: Job, view: int, edited: Collection[str] = ()
) -> bool:
    """Whether the frame may have been rendered for another version of its job's
    manifest entry: the journal's last done record of it carries another digest (a record
    without a digest, from before digests were kept, does not); or the journal has none
    and the job is ``edited`` (another of its frames was recorded under another digest),
    so a file of the frame on disk, written by a run killed before it recorded it, may be
    the old version's.

    Parameters
    ----------
    known : dict
        ``done_records``'s.
    job : Job
    view : int
    edited : collection of str
        ``edited_jobs``'s.

    Returns
    -------
    bool
    """
    if (job.id, view) not in known:
        return job.id in edited
    return known[(job.id, view)] not in (None, job.digest)


def edited_jobs(known: dict[tuple[Any, Any], Any], jobs: Sequence[Job]) -> set[str]:
    """The ids of the jobs of which the journal records a frame done under a digest other
    than the job's now: jobs whose manifest entry was edited since.

    Parameters
    ----------
    known : dict
        ``done_records``'s.
    jobs : sequence of Job

    Returns
    -------
    set of str
    """
    digest = {job.id: job.digest for job in jobs}
    return {i for (i, _), d in known.items() if d is not None and i in digest and d != digest[i]}


def done_records(records: Sequence[dict[str, Any]]) -> dict[tuple[Any, Any], Any]:
    """(id, view) of each frame a journal records done, to the job digest of its last
    such record (None: a record from before digests were kept).

    Parameters
    ----------
    records : sequence of dict
        ``read_journal``'s records.

    Returns
    -------
    dict of (id, view) to str or None
    """
    return {
        (r.get("id"), r.get("view")): r.get("job") for r in records if r.get("status") == "done"
    }


def output_decodes(path: str | os.PathLike[str]) -> bool:
    """Whether an output file is whole by a full decode (``--verify``): ``output_whole``
    first, then a PNG's every chunk checked against its CRC (Pillow's ``verify``; its
    decoder alone skips the image data's CRCs and missed 19 of 4,672 one-byte flips of a
    48 x 48 frame) and decoded to its last pixel, both by glshade's own decoders
    (``limits.open_image``); an NPY read in full by NumPy with ``allow_pickle=False``.
    A byte flipped anywhere in a PNG, or an NPY whose header names objects, is caught
    here and not by the size and ends alone.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bool
    """
    import numpy as np

    if not output_whole(path):
        return False
    path = Path(path)
    try:
        if path.suffix == ".png":
            with open_image(path) as im:
                im.verify()  # every chunk's CRC; the image is unusable after it
            with open_image(path) as im:
                im.load()
        elif path.suffix == ".npy":
            np.load(path, allow_pickle=False)
    except Exception:  # any failure to decode (Pillow and NumPy raise many kinds)
        return False
    return True


def frame_done(job: Job, view: int, verify: bool = False) -> bool:
    """Whether every output of a frame is there whole (``output_whole``; with ``verify``,
    ``output_decodes``).

    Parameters
    ----------
    job : Job
    view : int
    verify : bool
        Decode each output in full.

    Returns
    -------
    bool
    """
    whole = output_decodes if verify else output_whole
    return all(whole(p) for p in job.outputs(view))


CHUNK = 32  # consecutive views of one job handed to a worker at a time
RETRIES = 2  # fresh workers a chunk gets after the one holding it died
FRAME_TIMEOUT = 600.0  # seconds a worker may hold frames without a result: then it is hung


def results_file(
    manifest: Path, shard: tuple[int, int], results_path: str | os.PathLike[str] | None
) -> Path:
    """The results journal of a manifest's shard: ``results_path`` or its default.

    Parameters
    ----------
    manifest : pathlib.Path
    shard : (int, int)
        ``(i, n)``: shard i of n.
    results_path : str or os.PathLike, optional
        The file asked for (``--results``); default ``<manifest>.results.jsonl``, for
        shard i of n > 1 ``<manifest>.i-of-n.results.jsonl``.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> from pathlib import Path
    >>> results_file(Path("jobs.jsonl"), (1, 4), None).name
    'jobs.jsonl.1-of-4.results.jsonl'
    """
    i, n = shard
    suffix = f".{i}-of-{n}" if n > 1 else ""
    return Path(results_path or manifest.with_name(manifest.name + suffix + ".results.jsonl"))


def load_jobs(
    manifest: Path,
    allow: Sequence[str | os.PathLike[str]] = (),
    output_root: str | os.PathLike[str] | None = None,
) -> tuple[list[Job], list[dict[str, Any]]]:
    """Read and validate a manifest's jobs: the valid ones, and a record for each that is not.

    The files a job names must lie in the manifest's folder or a folder of ``allow``
    (``--allow-path``), and the loaders read them allowing the same folders. The files
    a job writes must lie, after symlinks, in ``output_root`` (default the manifest's
    folder) or a folder of ``allow`` (``manifest.confine_outputs``): a job that would
    write elsewhere is not valid, so nothing of it is rendered.

    Parameters
    ----------
    manifest : pathlib.Path
        A .jsonl or .toml manifest (``read_manifest``).
    allow : sequence of str or os.PathLike
        Folders besides the manifest's that jobs may read files from and write to.
    output_root : str or os.PathLike, optional
        The folder jobs write in (``--output-root``); default the manifest's.

    Returns
    -------
    jobs : list of Job
        The valid jobs, in the manifest's order.
    failures : list of dict
        Per job that is not valid, its journal record: ``id``, ``status`` ("failed"),
        ``line`` and ``error``.

    Raises
    ------
    FileNotFoundError
        There is no manifest.
    ValueError
        A TOML manifest that is not valid TOML or holds more than ``[[job]]`` tables; two
        frames that would write one path.
    """
    jobs: list[Job] = []
    failures = []
    limits = Limits().allowing(*allow)
    root = Path(manifest).resolve().parent if output_root is None else Path(output_root).resolve()
    where = "the manifest's folder" if output_root is None else "the output root"
    for k, raw in enumerate(read_manifest(manifest)):
        try:
            job = parse_job(raw, k, manifest=manifest, limits=limits)
            confine_outputs(job, [root, *limits.allow], where)
            jobs.append(job)
        except (ValueError, TypeError) as exc:
            job_id = str(raw.get("id", f"job{k}"))
            failures.append(
                {"id": job_id, "status": "failed", "line": raw.get("_line"), "error": str(exc)}
            )
    check_outputs(jobs)
    return jobs, failures


def _check_shard(shard: tuple[int, int]) -> None:
    i, n = shard
    if not (0 <= i < n):
        raise ValueError(f"shard: expected i/n with 0 <= i < n, got {i}/{n}")


def _check(shard: tuple[int, int], workers: int | None, retries: int, engine: str) -> int:
    if engine not in ("processes", "ray"):
        raise ValueError(f"engine: expected processes or ray, got {engine!r}")
    _check_shard(shard)
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    if retries < 0:
        raise ValueError(f"retries: must be >= 0, got {retries}")
    return workers


def _chunks(
    jobs: list[Job],
    shard: tuple[int, int],
    summary: Summary,
    resume: Journal | None = None,
    verify: bool = False,
) -> Iterator[Chunk]:
    """This shard's frames in chunks of one job's consecutive views, lazily. With a
    journal to ``resume``, a frame whose outputs are all whole (with ``verify``: decode)
    is counted as skipped instead, and recorded as done (found on disk) when the journal
    has no record of it (its run was killed between writing it and recording it)."""
    known: dict[tuple[Any, Any], Any] = {}
    edited: set[str] = set()
    if resume is not None:
        records, _ = read_journal(resume.path)
        known = done_records(records)
        edited = edited_jobs(known, jobs)
    for j, frames in groupby(iter_frames(jobs, shard), key=lambda f: f[0]):
        views: list[int] = []
        job = jobs[j]
        for _, v in frames:
            if resume is not None and not changed_since(known, job, v, edited):
                if frame_done(job, v, verify):
                    summary.skipped += 1
                    if (job.id, v) not in known:
                        resume.write(
                            {
                                "id": job.id,
                                "view": v,
                                "status": "done",
                                "outputs": job.outputs(v),
                                "found_on_disk": True,
                                "job": job.digest,
                            }
                        )
                    continue
            views.append(v)
            if len(views) == CHUNK:
                yield Chunk(j, views)
                views = []
        if views:
            yield Chunk(j, views)


def run_batch(
    manifest: str | os.PathLike[str],
    workers: int | None = None,
    shard: tuple[int, int] = (0, 1),
    resume: bool = False,
    write: bool = True,
    results_path: str | os.PathLike[str] | None = None,
    progress: bool | None = None,
    platform: str | None = None,
    engine: str = "processes",
    retries: int = RETRIES,
    allow: Sequence[str | os.PathLike[str]] = (),
    frame_timeout: float | None = FRAME_TIMEOUT,
    output_root: str | os.PathLike[str] | None = None,
    verify: bool = False,
    *,
    backend: str | None = None,
) -> Summary:
    """Render every frame of a manifest (this shard of it); returns the Summary.

    The results journal (see journal.py) is only opened, and appended to, once the
    manifest has been read. Jobs that are not valid are recorded as failed and the
    others rendered. A BOP job's scene JSON files are merged from its frames' records at
    the end.

    Parameters
    ----------
    manifest : str or os.PathLike
        A .jsonl or .toml manifest.
    workers : int, optional
        Worker processes (or Ray actors); default the CPU count, never more than there
        are chunks of frames.
    shard : (int, int)
        ``(i, n)``: render only shard i of n, the i-th of n contiguous, equal slices of
        the manifest's frames.
    resume : bool
        Skip frames whose outputs are all whole (recording them as done when the journal
        has no record of them).
    write : bool
        Write the outputs (false: render only, to time it).
    results_path : str or os.PathLike, optional
        The journal; default ``<manifest>.results.jsonl`` (shard i of n > 1:
        ``<manifest>.i-of-n.results.jsonl``).
    progress : bool, optional
        Draw a progress line on stderr; default when stderr is a terminal.
    platform : str, optional
        The workers' GL context platform (``"egl"``, ``"osmesa"``; default automatic).
    engine : str
        ``"processes"`` (supervised worker processes of this machine) or ``"ray"`` (Ray
        actors).
    retries : int
        Fresh workers a chunk gets after the one holding it died, before its frames are
        recorded as failed.
    allow : sequence of str or os.PathLike
        Folders besides the manifest's from which its jobs and their assets may read
        files, and to which they may write (``--allow-path``).
    output_root : str or os.PathLike, optional
        The folder jobs write in (``--output-root``); default the manifest's.
    frame_timeout : float, optional
        Seconds a worker process may hold frames with no result (or take to start)
        before it is killed as hung and its frames go to a fresh worker, as a dead
        worker's do; None or 0: no limit. Ray actors return a chunk at a time: a chunk
        gets this a frame (``engines.run_ray``).
    verify : bool
        With ``resume``: decode every output in full (``output_decodes``) before a frame
        is skipped, so a frame whose file is corrupt inside is rendered again.
    backend : str, optional
        The former name of ``platform``: still taken, with a DeprecationWarning.

    Returns
    -------
    Summary
        Its ``exit_status`` is the command's.

    Raises
    ------
    ValueError
        A bad engine, shard, worker or retry count; a manifest that cannot be read as
        jobs, or two frames that would write one path.
    FileNotFoundError
        There is no manifest.
    JournalLocked
        Another batch holds the journal, or one of the output folders (OutputsLocked).
    JournalError
        The journal cannot be opened or written.
    """
    if backend is not None:
        warnings.warn(
            "run_batch(backend=...) is now run_batch(platform=...)", DeprecationWarning, 2
        )
        platform = platform or backend
    workers = _check(shard, workers, retries, engine)
    if frame_timeout is not None and not frame_timeout >= 0:
        raise ValueError(f"frame_timeout: must be >= 0 seconds, got {frame_timeout}")
    timeout = frame_timeout or None  # 0: no limit
    if verify and not resume:
        raise ValueError("verify: only with resume (it decodes the outputs a resume skips)")
    manifest = Path(manifest)
    jobs, failures = load_jobs(manifest, allow, output_root)
    summary = Summary()
    t_start = time.perf_counter()
    outputs_held = locked_outputs(jobs, manifest) if write else contextlib.nullcontext()
    with outputs_held, Journal(results_file(manifest, shard, results_path)) as journal:
        journal.open_run(
            manifest,
            {
                "workers": workers,
                "shard": list(shard),
                "resume": resume,
                "write": write,
                "engine": engine,
                "platform": platform,
                "retries": retries,
                "frame_timeout": timeout,
                "verify": verify,
            },
        )
        for rec in failures:
            summary.failed_jobs.add(rec["id"])
            summary.note_error(f"job {rec['id']} (line {rec['line']})", rec["error"])
            journal.write(rec)
        lo, hi = shard_range(jobs, shard)
        summary.frames = hi - lo
        bar = Progress(summary.frames, sys.stderr.isatty() if progress is None else progress)
        tally = Tally(jobs, summary, journal.write, bar)
        n = max(1, min(workers, -(-summary.frames // CHUNK)))
        if summary.frames:
            chunks = _chunks(jobs, shard, summary, journal if resume else None, verify)
            if engine == "ray":
                run_ray(jobs, chunks, n, write, platform, tally, retries, timeout)
            else:
                run_processes(jobs, chunks, n, write, platform, tally, retries, timeout)
        if write:
            for job in jobs:
                if job.layout != "files":
                    try:
                        merge_coco(job)  # the COCO file of a coco job, or a BOP scene's
                        if job.bop is not None:
                            merge_bop(job)
                            write_bop_dataset(job)
                    except Exception as exc:  # the records stay: a resume merges them
                        journal.write(
                            {
                                "status": "failed",
                                "id": job.id,
                                "error": f"{job.layout}: {describe(exc)}",
                            }
                        )
                        summary.failed_jobs.add(job.id)
        bar.finish(summary)
        summary.seconds = time.perf_counter() - t_start
        journal.write(
            {
                "status": "summary",
                "frames": summary.frames,
                "done": summary.done,
                "skipped": summary.skipped,
                "failed_frames": summary.failed_frames,
                "missing": summary.missing,
                "failed_jobs": sorted(summary.failed_jobs),
                "workers_died": summary.workers_died,
                "seconds": summary.seconds,
                "interrupted": summary.interrupted,
                "exit_status": summary.exit_status,
            }
        )
    return summary


def dry_run(
    manifest: str | os.PathLike[str],
    shard: tuple[int, int] = (0, 1),
    out: Any = None,
    allow: Sequence[str | os.PathLike[str]] = (),
    output_root: str | os.PathLike[str] | None = None,
) -> int:
    """Print each frame of the shard (job, view, output paths) without rendering.

    Each job that is not valid gets a line with its error; the last line counts the
    frames, those already written and the jobs that are not valid.

    Parameters
    ----------
    manifest : str or os.PathLike
    shard : (int, int)
        ``(i, n)``: shard i of n.
    out : file-like, optional
        Where to print (default ``sys.stdout``).
    allow : sequence of str or os.PathLike
        Folders besides the manifest's that jobs may read files from and write to.
    output_root : str or os.PathLike, optional
        The folder jobs write in (``--output-root``); default the manifest's.

    Returns
    -------
    int
        0, or 1 when a job is not valid.

    Raises
    ------
    FileNotFoundError
        There is no manifest.
    ValueError
        A bad shard; as ``load_jobs``.
    """
    _check_shard(shard)
    out = out or sys.stdout
    manifest = Path(manifest)
    jobs, failures = load_jobs(manifest, allow, output_root)
    for rec in failures:
        print(f"job {rec['id']} (line {rec['line']}): {rec['error']}", file=out)
    count = existing = 0
    for j, v in iter_frames(jobs, shard):
        existing += frame_done(jobs[j], v)
        count += 1
        print(f"{jobs[j].id}\t{v}\t" + "\t".join(jobs[j].planned(v)), file=out)
    print(
        f"dry run: {count} frames in shard {shard[0]}/{shard[1]}, {existing} already "
        f"written, {len(failures)} job(s) not valid",
        file=out,
    )
    return 1 if failures else 0


def status(
    manifest: str | os.PathLike[str],
    shard: tuple[int, int] = (0, 1),
    results_path: str | os.PathLike[str] | None = None,
    out: Any = None,
    limit: int = 10,
    allow: Sequence[str | os.PathLike[str]] = (),
    output_root: str | os.PathLike[str] | None = None,
    verify: bool = False,
) -> int:
    """Print what the journal and the outputs say of the shard's frames.

    A frame is changed when the journal's last record of it was rendered for another
    version of its job's manifest entry (a resume renders it again); else done when
    every output is on disk whole, failed when its outputs are missing
    and the journal's last word on it is a failure, else missing. The report is lazy
    over views, as a run is: first the shard's frame count, the journal and every job
    that is not valid (printed before any frame is read), then up to ``limit`` failed,
    missing or changed frames as they are found, and last the count of each.

    Parameters
    ----------
    manifest : str or os.PathLike
    shard : (int, int)
        ``(i, n)``: shard i of n.
    results_path : str or os.PathLike, optional
        The journal (default as ``run_batch``'s).
    out : file-like, optional
        Where to print (default ``sys.stdout``).
    limit : int
        Failed or missing frames listed at most.
    allow : sequence of str or os.PathLike
        Folders besides the manifest's that jobs may read files from and write to.
    output_root : str or os.PathLike, optional
        The folder jobs write in (``--output-root``); default the manifest's.
    verify : bool
        Decode every output in full (``output_decodes``): a frame is done only when each
        decodes.

    Returns
    -------
    int
        0 when every frame is done and every job valid, else 1.

    Raises
    ------
    FileNotFoundError
        There is no manifest.
    ValueError
        A bad shard; as ``load_jobs``.
    """
    _check_shard(shard)
    out = out or sys.stdout
    manifest = Path(manifest)
    jobs, failures = load_jobs(manifest, allow, output_root)
    path = results_file(manifest, shard, results_path)
    records, bad = read_journal(path)
    errors: dict[tuple[str, int | None], str] = {}
    for rec in records:  # later records override earlier ones
        if rec.get("status") == "failed":
            for v in rec.get("views", [None]):
                errors[(str(rec.get("id")), v)] = rec.get("error", "")
        elif rec.get("status") == "done":
            errors.pop((str(rec.get("id")), rec.get("view")), None)
    known = done_records(records)
    edited = edited_jobs(known, jobs)
    runs = [r for r in records if r.get("status") == "run"]
    lo, hi = shard_range(jobs, shard)
    # what is known before the frames are read, printed at once: the frames are read
    # as they are generated (10^9 views take hours to read), their count comes last
    print(
        f"{manifest.name} shard {shard[0]}/{shard[1]}: {hi - lo} frames; "
        f"{len(failures)} job(s) not valid",
        file=out,
        flush=True,
    )
    print(
        f"journal {path}: {len(runs)} run(s), {len(records)} records"
        + (f", {bad} unreadable line(s)" if bad else ""),
        file=out,
        flush=True,
    )
    for rec in failures:
        print(f"  not valid: job {rec['id']} (line {rec['line']}): {rec['error']}", file=out)
    done = failed = missing = changed = shown = 0

    def show(line: str) -> None:
        nonlocal shown
        if shown < limit:
            shown += 1
            print(line, file=out, flush=True)

    for j, v in iter_frames(jobs, shard):
        job = jobs[j]
        if changed_since(known, job, v):
            changed += 1  # rendered for another version of the job's entry
            show(f"  changed: {job.id} view {v}: its manifest entry was edited")
            continue
        if frame_done(job, v, verify):
            if changed_since(known, job, v, edited):  # unrecorded: maybe the old version's
                changed += 1
                show(f"  changed: {job.id} view {v}: its manifest entry was edited")
            else:
                done += 1
            continue
        reason = errors.get((job.id, v), errors.get((job.id, None)))
        if reason is not None:
            failed += 1
            show(f"  failed: {job.id} view {v}: {reason}")
        else:
            missing += 1
            show(f"  missing: {job.id} view {v}")
    print(
        f"{done + failed + missing + changed} frames: "
        f"{done} done, {failed} failed, {missing} missing"
        + (f", {changed} changed since rendered" if changed else ""),
        file=out,
    )
    return 0 if failed == missing == changed == 0 and not failures else 1


def _shard(text: str | None) -> tuple[int, int]:
    if not text:
        return (0, 1)
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise ValueError(f"--shard: expected i/n, got {text!r}") from None
    if not 0 <= i < n:
        raise ValueError(f"--shard: expected i/n with 0 <= i < n, got {text}")
    return i, n


def main(args: Any) -> int:
    """The `glshade batch` command: a run, its ``--dry-run`` or its ``--status``.

    See cli.py for its flags.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``jobs``, ``shard`` (``"i/n"`` or None), ``results``,
        ``workers``, ``resume``, ``no_write``, ``progress``, ``platform``, ``engine``,
        and optionally ``retries``, ``frame_timeout``, ``allow_path``, ``output_root``,
        ``status``, ``dry_run``, ``verify``.

    Returns
    -------
    int
        The exit status: 0 every frame of the shard done, 1 a frame or job failed, 2
        another batch holds the journal, 130 interrupted; ``--status`` and ``--dry-run``
        return theirs.

    Raises
    ------
    ValueError
        A bad ``--shard`` or other argument, or a bad manifest (the ``glshade`` command
        exits 2).
    FileNotFoundError
        There is no manifest (exit 2).
    JournalError
        The journal cannot be written (exit 1).
    """
    shard = _shard(args.shard)
    allow = getattr(args, "allow_path", None) or ()
    root = getattr(args, "output_root", None)
    verify = getattr(args, "verify", False)
    if getattr(args, "status", False):
        return status(args.jobs, shard, args.results, allow=allow, output_root=root, verify=verify)
    if verify and not args.resume:
        raise ValueError(
            "--verify: only with --resume or --status (it decodes the outputs they count done)"
        )
    if getattr(args, "dry_run", False):
        return dry_run(args.jobs, shard, allow=allow, output_root=root)
    try:
        summary = run_batch(
            args.jobs,
            workers=args.workers,
            shard=shard,
            resume=args.resume,
            write=not args.no_write,
            results_path=args.results,
            progress=args.progress,
            platform=args.platform,
            engine=args.engine,
            retries=getattr(args, "retries", RETRIES),
            allow=allow,
            frame_timeout=getattr(args, "frame_timeout", FRAME_TIMEOUT),
            output_root=root,
            verify=verify,
        )
    except JournalLocked as exc:
        print(f"glshade batch: {exc}", file=sys.stderr)
        return 2
    fps = summary.done / summary.seconds if summary.seconds else 0.0
    steady = summary.steady_fps
    print(
        f"batch: {summary.done} frames rendered, {summary.skipped} skipped (resume), "
        f"{summary.failed_frames} frames failed, {len(summary.failed_jobs)} job(s) with a "
        f"failure, {summary.missing} not rendered; {summary.workers_died} worker(s) died; "
        f"{summary.seconds:.2f} s, {fps:.1f} frames/s"
        + (f" ({steady:.1f} after start-up)" if steady == steady else "")
        + (" (interrupted)" if summary.interrupted else "")
    )
    for what, why in summary.errors:
        print(f"  failed: {what}: {why}")
    if summary.errors:
        print(f"  (every failure: glshade batch {args.jobs} --status)")
    for pid, first, last in summary.workers:
        print(
            f"  worker {pid}: resident {first:.0f} MB after its first chunk, {last:.0f} MB "
            f"at the end ({last - first:+.1f} MB)"
        )
    return summary.exit_status

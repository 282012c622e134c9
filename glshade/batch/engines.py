"""Engines: supervised worker processes on this machine, or Ray actors.

Both take chunks from a lazy iterator, so a shard of any size is generated as it is
rendered. A worker that dies (a signal, an exit status) is noticed: the frames it held
and had not reported go back to the front of the queue and a fresh worker takes them; a
chunk whose worker died more than ``retries`` times is recorded as failed with the
reason. A worker that cannot create its GL context says why; when no worker can, every
frame left fails with that reason.
"""

from __future__ import annotations

import glob
import multiprocessing as mp
import os
import pickle
import re
import signal
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from ..bop import MASK_FOLDERS
from .manifest import Job
from .tally import Chunk, Tally
from .worker import describe, worker_main

STOP_GRACE = 10.0  # seconds workers get to leave after SIGINT or SIGTERM, then SIGKILL
TRACKER_GRACE = 5.0  # seconds the resource tracker a run started gets to exit, then SIGKILL
IN_FLIGHT = 2  # chunks handed to a worker ahead, so it never waits for the next


class ChunkQueue:
    """Chunks to render: requeued ones first, then the lazy source.

    Parameters
    ----------
    source : iterator of Chunk
        The shard's chunks, generated as they are taken.
    """

    def __init__(self, source: Iterator[Chunk]) -> None:
        self.source, self.front = source, deque[Chunk]()

    def pop(self) -> Chunk | None:
        """The next chunk: the last one requeued, else the source's next.

        Returns
        -------
        Chunk or None
            None when both are empty.
        """
        if self.front:
            return self.front.popleft()
        return next(self.source, None)

    def requeue(self, chunk: Chunk) -> None:
        """Put ``chunk`` back at the front: it is the next one popped.

        Parameters
        ----------
        chunk : Chunk
        """
        self.front.appendleft(chunk)

    def drain(self) -> Iterator[Chunk]:
        """Pop every chunk left, the source's included.

        Yields
        ------
        Chunk
        """
        while (c := self.pop()) is not None:
            yield c


def exit_reason(exitcode: int | None) -> str:
    """A dead process's exit status in words.

    Parameters
    ----------
    exitcode : int or None
        ``multiprocessing.Process.exitcode``: negative for a signal.

    Returns
    -------
    str

    Examples
    --------
    >>> exit_reason(-9), exit_reason(3), exit_reason(None)
    ('killed by SIGKILL', 'exit status 3', 'no exit status')
    """
    if exitcode is None:
        return "no exit status"
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit status {exitcode}"


def died(tally: Tally, queue: ChunkQueue, held: list[Chunk], reason: str, retries: int) -> None:
    """Put back what a dead worker held: its first chunk (the one it was rendering) with
    one more attempt, or failed past ``retries``; the others as they were.

    Parameters
    ----------
    tally : Tally
        Records the frames that fail.
    queue : ChunkQueue
        Gets the chunks back, at its front.
    held : list of Chunk
        The chunks the worker held, the one it was rendering first; only their views not
        yet reported.
    reason : str
        How it died (``exit_reason``), for the failure's record.
    retries : int
        Fresh workers a chunk gets before its frames fail.
    """
    for k, chunk in enumerate(held):
        if not chunk.views:
            continue
        if k == 0:
            chunk = Chunk(chunk.j, chunk.views, chunk.attempts + 1)
            if chunk.attempts > retries:
                tally.failed(
                    chunk.j,
                    chunk.views,
                    f"worker {reason} ({chunk.attempts} times on these frames)",
                )
                continue
        queue.requeue(chunk)


def remove_temporaries(paths: list[str]) -> None:
    """Remove what atomic_write left beside these outputs (``.NAME.*``) when the process
    writing them was killed.

    Parameters
    ----------
    paths : list of str
        Output files; a temporary file that cannot be removed is left.
    """
    for path in map(Path, paths):
        _unlink(path.parent.glob(f".{glob.escape(path.name)}.*"))


def remove_frame_temporaries(job: Job, view: int) -> None:
    """Remove the temporary files a killed worker left of one frame (a BOP frame's masks too).

    Parameters
    ----------
    job : Job
    view : int
    """
    remove_temporaries(job.outputs(view))
    if job.bop is not None:
        for kind in MASK_FOLDERS:
            _unlink(Path(job.root, kind).glob(f".{view:06d}_[0-9]*.png.*"))


def _unlink(paths: Iterator[Path]) -> None:
    for tmp in paths:
        try:
            tmp.unlink()
        except OSError:
            pass


@dataclass
class _Worker:
    proc: Any
    conn: Any
    ready: bool = False
    held: list[tuple[int, Chunk]] = field(default_factory=list)  # (chunk id, views left)
    heard: float = field(default_factory=time.monotonic)  # its last message, or work given
    hung: bool = False  # killed by the supervisor: no frame within the frame timeout
    leaving: bool = False  # told to exit: it has the frame timeout to do so
    killed: str | None = None  # why the supervisor killed it after a stop signal

    def leave(self) -> None:
        self.leaving, self.heard = True, time.monotonic()
        _send(self.conn, None)


def run_processes(
    jobs: list[Job],
    chunks: Iterator[Chunk],
    n_workers: int,
    write: bool,
    platform: str | None,
    tally: Tally,
    retries: int,
    frame_timeout: float | None = None,
) -> None:
    """Render the chunks on supervised worker processes (spawned: no GL state is
    inherited). SIGINT or SIGTERM lets each worker finish its frame in hand, then stops.

    A worker that dies has its frames put back (``died``) and is replaced; so does one
    that holds frames, or has not started, and sends nothing for ``frame_timeout``
    seconds: it is killed as hung. When more than ``retries`` workers fail to start and
    none is ready, every frame left fails with the reason (``GL context: ...``). The
    results go to ``tally``; an interruption sets ``tally.summary.interrupted``.

    Parameters
    ----------
    jobs : list of Job
        The manifest's valid jobs, sent to each worker.
    chunks : iterator of Chunk
        The shard's chunks, taken as workers need them.
    n_workers : int
        Worker processes to keep running.
    write : bool
        Whether the workers write the frames' files.
    platform : str or None
        The workers' GL context platform (EGL, OSMesa).
    tally : Tally
    retries : int
        Fresh workers a chunk gets after the one holding it died; also the workers that
        may fail to start before the run gives up.
    frame_timeout : float, optional
        Seconds a worker may go without a result (a frame done or failed) while it holds
        frames, or without starting; None: forever.
    """
    from multiprocessing import resource_tracker

    tracker: Any = resource_tracker._resource_tracker  # its state is private: read with care
    ours = getattr(tracker, "_fd", None) is None  # the first worker's spawn starts it
    supervisor = _Supervisor(jobs, chunks, write, platform, tally, retries, frame_timeout)
    try:
        supervisor.run(n_workers)
    finally:
        if ours:
            stop_resource_tracker()


def stop_resource_tracker(grace: float = TRACKER_GRACE) -> None:
    """Stop multiprocessing's resource tracker, within ``grace`` seconds: told to exit
    (its pipe closed, as multiprocessing does), then killed if it has not.

    Spawning the workers starts the tracker, which holds this process's stderr; left
    running, a stopped (SIGSTOP) or stuck tracker outlived the batch and held its stderr
    open, so a caller reading it (a pipe, ``subprocess``) waited for ever after the
    summary. ``run_processes`` calls this only for a tracker its own workers started
    (one already running is the caller's, with resources of its own). The workers
    register nothing with it (pipes, no semaphores nor shared memory), so it has nothing
    to clean up when killed.

    Parameters
    ----------
    grace : float
        Seconds it gets to exit by itself.
    """
    from multiprocessing import resource_tracker

    tracker: Any = resource_tracker._resource_tracker  # its state is private: read with care
    with tracker._lock:
        fd, pid = getattr(tracker, "_fd", None), getattr(tracker, "_pid", None)
        if fd is None or pid is None:
            return
        tracker._fd = tracker._pid = None  # a later spawn starts a fresh one
        os.close(fd)  # end of file: a healthy tracker exits
        deadline = time.monotonic() + grace
        try:
            while os.waitpid(pid, os.WNOHANG) == (0, 0):
                if time.monotonic() > deadline:
                    os.kill(pid, signal.SIGKILL)  # a stopped process dies of it too
                    os.waitpid(pid, 0)
                    return
                time.sleep(0.02)
        except (ChildProcessError, ProcessLookupError):
            pass  # reaped already


class _Supervisor:
    """run_processes's state: the workers, the queue of chunks, and what went wrong."""

    def __init__(
        self,
        jobs: list[Job],
        chunks: Iterator[Chunk],
        write: bool,
        platform: str | None,
        tally: Tally,
        retries: int,
        frame_timeout: float | None,
    ) -> None:
        self.ctx = mp.get_context("spawn")
        self.stop = self.ctx.RawValue("b", 0)  # lock-free: a worker killed mid-read holds none
        self.queue = ChunkQueue(chunks)
        self.jobs, self.write, self.platform = jobs, write, platform
        self.tally, self.summary = tally, tally.summary
        self.retries, self.frame_timeout = retries, frame_timeout
        self.workers: list[_Worker] = []
        self.next_id = 0
        self.startup_failures = 0
        self.fatal: str | None = None
        self.interrupted = threading.Event()
        self.grace = STOP_GRACE  # seconds the workers get to leave after a stop signal
        self.stopping_since: float | None = None
        self.signals = 0

    def spawn(self) -> None:
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(
            target=worker_main,
            args=(self.jobs, child, self.stop, self.write, self.platform, os.getpid()),
            daemon=True,
        )
        proc.start()
        child.close()
        self.workers.append(_Worker(proc, parent))

    def feed(self, w: _Worker) -> None:
        while w.ready and len(w.held) < IN_FLIGHT and not self.stop.value:
            chunk = self.queue.pop()
            if chunk is None:
                return
            self.next_id += 1
            if not w.held:  # idle until now: its clock starts with this work
                w.heard = time.monotonic()
            w.held.append((self.next_id, Chunk(chunk.j, list(chunk.views), chunk.attempts)))
            try:
                w.conn.send(("chunk", self.next_id, chunk.j, chunk.views))
            except OSError:  # it died: reap() puts the chunk back with the others it held
                return

    @staticmethod
    def settle(w: _Worker, cid: int, views: list[int]) -> None:
        for held_id, chunk in w.held:
            if held_id == cid:
                chunk.views = [v for v in chunk.views if v not in views]
        w.held = [(i, c) for i, c in w.held if c.views]

    def handle(self, w: _Worker, msg: tuple[Any, ...]) -> None:
        w.heard = time.monotonic()
        kind = msg[0]
        if kind in ("done", "failed"):
            self.tally.message(msg)
            self.settle(w, msg[1], [msg[3]] if kind == "done" else msg[3])
        elif kind == "ready":
            w.ready = True
        elif kind == "fatal":
            self.startup_failures += 1
            self.tally.record({"status": "worker failed", "pid": w.proc.pid, "error": msg[1]})
            self.fatal = msg[1]
        elif kind == "exit":
            self.summary.workers.append((msg[1], msg[2], msg[3]))

    def reap(self, w: _Worker) -> None:
        """The worker's process has ended: read what it sent, then put back its frames."""
        try:
            while w.conn.poll():
                self.handle(w, w.conn.recv())
        except (EOFError, OSError):
            pass
        w.proc.join()
        self.workers.remove(w)
        w.conn.close()
        held = [c for _, c in w.held]
        if w.proc.exitcode == 0 and (not held or self.stop.value):
            return  # it left as asked: after a stop, the frames it held are not rendered
        reason = w.killed or (
            f"hung: no result in {self.frame_timeout:g} s, killed"
            if w.hung
            else exit_reason(w.proc.exitcode)
        )
        if not w.ready and self.fatal is None:
            self.startup_failures += 1
        self.summary.workers_died += 1
        self.tally.record(
            {
                "status": "worker died",
                "pid": w.proc.pid,
                "reason": reason,
                "exitcode": w.proc.exitcode,
                "frames_held": sum(len(c.views) for c in held),
            }
        )
        for chunk in held:  # its temporary files: never renamed into place
            for v in chunk.views:
                remove_frame_temporaries(self.jobs[chunk.j], v)
        if not self.stop.value:
            died(self.tally, self.queue, held, reason, self.retries)

    def on_signal(self, signum: int, frame: Any) -> None:
        self.interrupted.set()
        self.stop.value = 1
        self.signals += 1
        if self.stopping_since is None:
            self.stopping_since = time.monotonic()

    def kill_when_stopped(self) -> None:
        """After a stop signal, the workers have ``grace`` seconds to finish the frame in
        hand and leave (as SLURM's KillWait), then are killed; a second signal kills them
        at once. A stopped (SIGSTOP) or hung worker no longer holds the exit."""
        if self.stopping_since is None:
            return
        late = time.monotonic() - self.stopping_since > self.grace
        if late or self.signals > 1:
            for w in self.workers:
                if w.proc.is_alive() and w.killed is None:
                    after = "a second signal" if self.signals > 1 else f"{self.grace:g} s"
                    w.killed = f"killed after the stop signal ({after})"
                    w.proc.kill()

    def listen(self) -> None:
        """Wait up to 0.5 s for the workers: handle what they send, reap those that ended."""
        by_key: dict[Any, _Worker] = {}
        for w in self.workers:
            by_key[w.conn] = w
            by_key[w.proc.sentinel] = w
        for key in wait(list(by_key), timeout=0.5):
            w = by_key[key]
            if w not in self.workers:
                continue
            if key != w.proc.sentinel:  # a message, or the pipe closed
                try:
                    self.handle(w, w.conn.recv())
                    continue
                except (EOFError, OSError, pickle.UnpicklingError):
                    pass
                w.proc.join(timeout=5)
            if not w.proc.is_alive():
                self.reap(w)

    def kill_hung(self) -> None:
        """Kill each worker that holds frames, starts or leaves, and has said nothing for
        the frame timeout: its sentinel fires, and reap() puts its frames back."""
        now = time.monotonic()
        for w in self.workers:
            late = self.frame_timeout is not None and now - w.heard > self.frame_timeout
            busy = w.held or not w.ready or w.leaving
            if late and busy and not w.hung and w.proc.is_alive():
                w.hung = True
                w.proc.kill()

    def give_up(self) -> bool:
        """When no worker can start here, fail every frame left with the reason."""
        if self.startup_failures <= self.retries or any(w.ready for w in self.workers):
            return False
        reason = self.fatal or "workers died before their GL context was ready"
        for w in self.workers:
            w.leave()
        for chunk in self.queue.drain():
            self.tally.failed(chunk.j, chunk.views, f"GL context: {reason}")
        return True

    def run(self, n_workers: int) -> None:
        old = {s: signal.signal(s, self.on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            first = self.queue.pop()
            if first is None:
                return
            self.queue.requeue(first)
            for _ in range(n_workers):
                self.spawn()
            finishing = False
            while self.workers:
                for w in self.workers:
                    self.feed(w)
                if not finishing and (
                    self.stop.value or not any(w.held for w in self.workers)
                ):  # nothing in hand anywhere: done unless the queue still has chunks
                    if self.stop.value or (c := self.queue.pop()) is None:
                        finishing = True
                        for w in self.workers:
                            w.leave()
                    else:
                        self.queue.requeue(c)
                self.listen()
                self.kill_hung()
                self.kill_when_stopped()
                if finishing or self.stop.value:
                    continue
                if self.give_up():
                    finishing = True
                    continue
                while len(self.workers) < n_workers and self.startup_failures <= self.retries:
                    self.spawn()
        finally:
            self.stop.value = 1
            for w in self.workers:
                _send(w.conn, None)
            for w in self.workers:
                w.proc.join(timeout=10)
                if w.proc.is_alive():
                    w.proc.kill()
                    w.proc.join()
            for s, handler in old.items():
                signal.signal(s, handler)
        self.summary.interrupted = self.summary.interrupted or self.interrupted.is_set()


def _send(conn: Any, msg: Any) -> None:
    try:
        conn.send(msg)
    except OSError:
        pass


# -- Ray ----------------------------------------------------------------------------


class _RayRenderer:
    """A Ray actor (made with ray.remote at run time): one Renderer, one scene cache."""

    def __init__(self, jobs: list[Job], write: bool, platform: str | None) -> None:
        from ..backends import make_gl

        self.jobs, self.write = jobs, write
        self.renderer = make_gl(platform=platform)
        self.cache: dict[str, Any] = {}

    def run(self, j: int, views: list[int]) -> tuple[float, list[tuple[Any, ...]]]:
        """Render and write views of job j: the seconds it took, and its messages."""
        from .worker import render_chunk, write_job_frame

        t0 = time.perf_counter()
        out: list[tuple[Any, ...]] = []
        for item in render_chunk(self.renderer, self.cache, self.jobs[j], views):
            if item[0] == "failed":
                out.append(("failed", 0, j, item[1], item[2]))
                continue
            _, v, image, seconds, record = item
            try:
                paths = write_job_frame(self.jobs[j], v, image, record) if self.write else []
            except Exception as exc:
                out.append(("failed", 0, j, [v], f"write: {describe(exc)}"))
                continue
            out.append(("done", 0, j, v, paths, seconds))
        return time.perf_counter() - t0, out


def _ray_reason(exc: BaseException) -> str:
    """The line of a Ray actor's death that names the error (its creation task's
    exception when there is one), without terminal colours."""
    lines = [re.sub(r"\x1b\[[0-9;]*m", "", x).strip() for x in str(exc).splitlines()]
    named = [x for x in lines if re.match(r"^[\w.]*(Error|Exception)\b", x)]
    return (named[-1] if named else next((x for x in lines if x), "no reason given"))[:300]


def run_ray(
    jobs: list[Job],
    chunks: Iterator[Chunk],
    n_actors: int,
    write: bool,
    platform: str | None,
    tally: Tally,
    retries: int,
    frame_timeout: float | None = None,
) -> None:
    """The same chunks on Ray actors, one Renderer each (a local Ray instance is started
    when none is running; an existing cluster, ray.init(address=...), is used as it is).
    The actors belong to this driver: Ray kills them when it goes. An actor that dies
    is replaced and its chunk retried, as with worker processes; when more than
    ``retries`` actors have died before rendering anything and none has rendered, no
    actor can render here (no GL context, say): every frame left fails at once, with the
    reason. SIGTERM stops the run as Ctrl-C does.

    An actor returns a chunk's frames together, so the frame timeout bounds a chunk:
    ``frame_timeout`` seconds a frame it holds, and one more for an actor's start. Past
    that the actor is hung: it is killed (``ray.kill``: ``ray.cancel(force=True)`` is
    refused for actor tasks) and recorded as a worker process would be (``hung: no
    result in N s a frame, killed``), and its chunk goes to a fresh actor.

    Parameters
    ----------
    jobs : list of Job
    chunks : iterator of Chunk
    n_actors : int
        Actors, one CPU each (and the local instance's CPUs when one is started).
    write : bool
        Whether the actors write the frames' files.
    platform : str or None
        The actors' GL context platform.
    tally : Tally
        Gets the results; Ctrl-C or SIGTERM sets ``tally.summary.interrupted``.
    retries : int
        Fresh actors a chunk gets after the one holding it died.
    frame_timeout : float, optional
        Seconds a frame; None: no limit.

    Raises
    ------
    ImportError
        Ray is not installed (the ``ray`` extra).
    """
    import ray
    from ray.exceptions import RayActorError

    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=n_actors, include_dashboard=False, log_to_driver=False)
    queue = ChunkQueue(chunks)

    def on_sigterm(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt  # as Ctrl-C: the results so far are recorded

    main = threading.current_thread() is threading.main_thread()  # signals: main only
    old_handler = signal.signal(signal.SIGTERM, on_sigterm) if main else None
    running: dict[Any, tuple[int, Chunk]] = {}
    deadline: dict[Any, float] = {}  # monotonic seconds by which each chunk must return
    try:
        actor = ray.remote(num_cpus=1, max_restarts=0)(_RayRenderer)
        actors: list[Any] = [actor.remote(jobs, write, platform) for _ in range(n_actors)]
        served = [False] * n_actors  # the actor in this slot has rendered a chunk
        rendered = False  # any actor has
        startup_failures = 0
        fatal: str | None = None  # no actor can render here: fail what is left
        idle = list(range(n_actors))
        while True:
            while fatal is None and idle and (chunk := queue.pop()) is not None:
                a = idle.pop()
                ref = actors[a].run.remote(chunk.j, chunk.views)
                running[ref] = (a, chunk)
                if frame_timeout is not None:
                    frames = len(chunk.views) + (not served[a])  # and its start
                    deadline[ref] = time.monotonic() + frame_timeout * frames
            if not running:
                break
            for ref in [r for r, t in deadline.items() if t < time.monotonic()]:
                a, chunk = running.pop(ref)
                del deadline[ref]
                ray.kill(actors[a], no_restart=True)
                reason = f"hung: no result in {frame_timeout:g} s a frame, killed"
                tally.summary.workers_died += 1
                tally.record({"status": "worker died", "reason": reason})
                for v in chunk.views:  # what its writes left
                    remove_frame_temporaries(jobs[chunk.j], v)
                died(tally, queue, [chunk], reason, retries)
                actors[a], served[a] = actor.remote(jobs, write, platform), False
                idle.append(a)
            if not running:
                continue
            ready, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            for ref in ready:
                a, chunk = running.pop(ref)
                deadline.pop(ref, None)
                try:
                    took, messages = ray.get(ref)
                except RayActorError as exc:
                    reason = "died: " + _ray_reason(exc)
                    tally.summary.workers_died += 1
                    tally.record({"status": "worker died", "reason": reason})
                    startup_failures += not served[a]
                    if fatal is None and startup_failures > retries and not rendered:
                        fatal = reason
                    if fatal is not None:
                        tally.failed(chunk.j, chunk.views, f"GL context: {fatal}")
                        continue
                    died(tally, queue, [chunk], reason, retries)
                    actors[a], served[a] = actor.remote(jobs, write, platform), False
                    idle.append(a)
                    continue
                served[a] = rendered = True
                tally.messages(messages, took)
                idle.append(a)
        if fatal is not None:
            for chunk in queue.drain():
                tally.failed(chunk.j, chunk.views, f"GL context: {fatal}")
    except KeyboardInterrupt:
        tally.summary.interrupted = True
    finally:
        if main:
            signal.signal(signal.SIGTERM, old_handler)
        if started:
            ray.shutdown()
        for _, chunk in running.values():  # stopped mid-chunk: what their writes left
            for v in chunk.views:
                remove_frame_temporaries(jobs[chunk.j], v)

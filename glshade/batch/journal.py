"""The results file as a journal: append-only, one complete JSON line a write, locked.

Every run appends, resumes included, so the file lists every frame of the batch. A run
opens with a ``run`` record and closes with a ``summary``; every record carries the run's
id. Lines are written with one write(2) each; a failed write is cut back off, so the file
holds only whole lines, and raises JournalError (the batch stops). An exclusive
``fcntl`` lock on the file keeps a second batch from writing the same journal.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
import uuid
from pathlib import Path
from typing import Any


class JournalError(RuntimeError):
    """The results file could not be opened or written: the batch stops."""


class JournalLocked(RuntimeError):
    """Another batch holds the results file."""


class Journal:
    """An open, locked results file; ``write`` appends one record.

    A context manager: leaving the ``with`` block closes it (``close``).

    Parameters
    ----------
    path : str or os.PathLike
        The results file (JSON Lines), made with its folder when missing and always
        appended to.

    Attributes
    ----------
    path : pathlib.Path
    run : str
        This run's id (12 hex digits), added to every record written.

    Raises
    ------
    JournalError
        The file cannot be opened.
    JournalLocked
        Another batch holds the file's lock.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.run = uuid.uuid4().hex[:12]
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        except OSError as exc:
            raise JournalError(f"results file {self.path}: cannot open ({exc.strerror})") from exc
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise JournalLocked(
                f"results file {self.path} is held by another batch still running; "
                "wait for it to finish (or give --results another file)"
            ) from None

    def write(self, record: dict[str, Any]) -> None:
        """Append ``record`` with the run's id as one JSON line, in one write(2).

        Parameters
        ----------
        record : dict
            JSON-serialisable; its ``run`` key, if any, is replaced by the run's id.

        Raises
        ------
        JournalError
            The write failed or was short (the line is cut back off: the file keeps
            whole lines only).
        """
        data = (json.dumps(dict(record, run=self.run)) + "\n").encode()
        end = os.lseek(self.fd, 0, os.SEEK_END)
        try:
            n = os.write(self.fd, data)
            if n != len(data):
                raise OSError(28, os.strerror(28))  # a short write: the disk is full
        except OSError as exc:
            try:
                os.ftruncate(self.fd, end)  # leave whole lines only
            except OSError:
                pass
            raise JournalError(
                f"results file {self.path}: cannot write ({exc.strerror}); the batch stops"
            ) from exc

    def open_run(self, manifest: Path, args: dict[str, Any]) -> None:
        """Write the run's opening ``run`` record.

        It holds the start time (UTC), the manifest, the command line, ``args``, the
        host, the process id and glshade's version.

        Parameters
        ----------
        manifest : pathlib.Path
        args : dict
            The run's settings (workers, shard, resume, ...), as the record's ``args``.

        Raises
        ------
        JournalError
            As ``write``.
        """
        from .._version import __version__

        self.write(
            {
                "status": "run",
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "manifest": str(manifest),
                "argv": sys.argv[1:],
                "args": args,
                "host": socket.gethostname(),
                "pid": os.getpid(),
                "glshade": __version__,
            }
        )

    def close(self) -> None:
        """Flush the file to disk, unlock and close it; closing again does nothing."""
        if self.fd < 0:
            return
        try:
            os.fsync(self.fd)
        except OSError:
            pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = -1

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def read_journal(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], int]:
    """The records of a results file, and how many of its lines are not JSON objects.

    Parameters
    ----------
    path : str or os.PathLike
        The results file; a missing one has no records.

    Returns
    -------
    records : list of dict
        In the file's order (later records of a frame override earlier ones).
    bad : int
        Lines that are not JSON objects (blank lines are not counted).
    """
    records, bad = [], 0
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        return [], 0
    for line in text.splitlines():
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except ValueError:
            bad += 1
            continue
        if isinstance(rec, dict):
            records.append(rec)
        else:
            bad += 1
    return records, bad

"""The results file as a journal: append-only, one complete JSON line a write, locked.

Every run appends, resumes included, so the file lists every frame of the batch. A run
opens with a ``run`` record and closes with a ``summary``; every record carries the run's
id. Lines are written with one write(2) each; a failed write is cut back off, so the file
holds only whole lines, and raises JournalError (the batch stops). An exclusive
``fcntl`` lock on the file keeps a second batch from writing the same journal.

A journal is read back as untrusted text: a line that is not valid UTF-8, not JSON, or
not a record of the journal's shape (``id`` a string, ``view`` an integer, ``views`` a
list of integers, ``status`` and ``error`` strings) is skipped with a JournalWarning
naming the file and the line; a last line cut short (a write torn by a crash) is cut
off, with a warning, before a run appends, so no record is glued onto it.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
import uuid
import warnings
from pathlib import Path
from typing import Any


class JournalError(RuntimeError):
    """The results file could not be opened or written: the batch stops."""


class JournalLocked(RuntimeError):
    """Another batch holds the results file."""


class JournalWarning(UserWarning):
    """A line of the results file was skipped or cut off; the message names the file and
    the line."""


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
        try:
            self._trim_torn_line()
        except OSError as exc:
            os.close(self.fd)
            raise JournalError(f"results file {self.path}: cannot read ({exc.strerror})") from exc

    def _trim_torn_line(self) -> None:
        """End the file with a whole line before appending: a last line without its
        newline is given one when it is a whole record, else cut off (a torn write)."""
        size = os.lseek(self.fd, 0, os.SEEK_END)
        if size == 0:
            return
        with open(self.path, "rb") as fh:
            start, tail = size, b""
            while start > 0:  # back to the last newline, a block at a time
                step = min(start, 1 << 16)
                start -= step
                fh.seek(start)
                tail = fh.read(step) + tail
                cut = tail.rfind(b"\n")
                if cut >= 0:
                    start, tail = start + cut + 1, tail[cut + 1 :]
                    break
            if not tail:
                return
            fh.seek(0)
            line = fh.read(start).count(b"\n") + 1
        if _record(tail) is not None:
            os.write(self.fd, b"\n")
            return
        os.ftruncate(self.fd, start)
        warnings.warn(
            f"results file {self.path}: line {line} was cut short (a torn write, "
            f"{len(tail)} bytes); removed before appending",
            JournalWarning,
            stacklevel=3,
        )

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


#: The types a record's keys must have when present (the keys the batch reads back).
_RECORD_TYPES: dict[str, type] = {"id": str, "view": int, "status": str, "error": str}


def _record(line: bytes) -> dict[str, Any] | None:
    """A journal line as a record, or None when it is not one (not UTF-8, not JSON, not an
    object, or a key of the wrong type)."""
    try:
        rec = json.loads(line.decode("utf-8"))
    except (ValueError, RecursionError):  # UnicodeDecodeError is a ValueError
        return None
    if not isinstance(rec, dict):
        return None
    for key, kind in _RECORD_TYPES.items():
        value = rec.get(key)
        if value is not None and (not isinstance(value, kind) or isinstance(value, bool)):
            return None
    views = rec.get("views")
    if views is not None and not (
        isinstance(views, list)
        and all(isinstance(v, int) and not isinstance(v, bool) for v in views)
    ):
        return None
    return rec


def read_journal(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], int]:
    """The records of a results file, and how many of its lines are not records.

    Each line that is not a record (not UTF-8, not JSON, not an object, a key of the
    wrong type: ``_record``) is skipped, and one JournalWarning names the file and the
    first such lines.

    Parameters
    ----------
    path : str or os.PathLike
        The results file; a missing one has no records.

    Returns
    -------
    records : list of dict
        In the file's order (later records of a frame override earlier ones).
    bad : int
        Lines that are not records (blank lines are not counted).
    """
    records, bad = [], []
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return [], 0
    for number, line in enumerate(data.split(b"\n"), start=1):
        if not line.strip():
            continue
        rec = _record(line)
        if rec is None:
            bad.append(number)
        else:
            records.append(rec)
    if bad:
        shown = ", ".join(str(n) for n in bad[:5]) + (", ..." if len(bad) > 5 else "")
        warnings.warn(
            f"results file {path}: {len(bad)} line(s) skipped, not records of a journal "
            f"(invalid UTF-8 or JSON, or a key of the wrong type): line {shown}",
            JournalWarning,
            stacklevel=2,
        )
    return records, len(bad)

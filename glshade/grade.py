"""Grading a class (SPEC section 12): every student's GLSL lighting checked in worker
processes with a time and a memory limit, scored by a rubric, one row per student.

Students: each ``.glsl`` file of the folder is one student (named by its file name), and
each subfolder one student (named by the folder) whose GLSL is its ``lighting.glsl``, or
else its only ``.glsl`` file. Hidden names (``.git``) are skipped.

Isolation: the GPU part runs in ``Worker`` processes, each a fresh interpreter (no GL
state of the parent is inherited), each with one OpenGL context that it reuses for student after
student, and an address-space limit (``resource.setrlimit(RLIMIT_AS)``). A student whose
check passes its time limit, or whose shader kills the process (a driver crash, memory
run out), costs only that student: the worker is ended and the next student gets a new
one. Every student ends in one of ``STATUSES``:

- ``graded``: the check ran; the score is the rubric's;
- ``compile_error``: the GLSL did not compile, glshade refused it (a redefined name of
  lighting.glsl), or it defines none of lighting.glsl's functions (an empty file); 0;
- ``timeout``: past the time limit (a runaway loop, a compile that never returns); 0;
- ``crash``: the worker died or raised (memory, the driver, a program that lost its
  outputs); 0.

The score, 0 to 100, is a nested weighted mean (``Rubric``): per lighting term, per
shading, per light type, per hard-case group, and the cases of a group alike. A case's
term passes when the whole case passes, or when the term rendered alone does
(``RenderOptions.terms``): so a student who forgot ``ka`` loses the ambient term's
weight, not every case.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import queue
import signal
import threading
import time
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from .check import (
    CASES,
    LIGHT_TYPES,
    SHADINGS,
    CheckResult,
    Tolerance,
    _compare,
    _gpu,
    _reference,
    _todo_functions,
    diagnose,
    run_check,
    write_report,
)
from .image import write_text
from .model import NUMPY_FUNCTIONS, ShadingModel
from .scene import TERMS, make_options

__all__ = [
    "DEFAULT_RUBRIC",
    "MEMORY",
    "STATUSES",
    "TIMEOUT",
    "Job",
    "Rubric",
    "StudentGrade",
    "Worker",
    "check_isolated",
    "find_students",
    "grade_folder",
    "load_reference",
    "write_csv",
    "write_json",
]

STATUSES = ("graded", "compile_error", "timeout", "crash")
TIMEOUT = 60.0  # seconds per student: a passing one takes 0.2-2 s, a failing one 0.6-6 s
MEMORY = 4096  # MiB of address space per worker: a check peaks near 1.1 GiB (measured)
START_TIMEOUT = 120.0  # seconds a new worker may take to import and make its context

DEFAULT_RUBRIC = """\
# glshade grade's default rubric. The score is a nested weighted mean: each table's
# weights are shares of the level above (only their ratios matter); a case's term
# passes when the case passes, or the term rendered alone does.

[terms]          # SPEC section 4's three terms: the lit terms are the exercise's work
ambient = 20
diffuse = 40
specular = 40

[shadings]       # the same lighting, per vertex, per fragment and per face
flat = 1
gouraud = 1
phong = 1

[lights]         # SPEC section 13: point lights are the exercise, suns and spots extra
point = 60
sun = 20
spot = 20

[groups]         # the hard-case groups a light type's cases fall in
plain = 40       # the lit sphere and quad: the equations themselves
hard = 25        # SPEC section 5's light behind, grazing, on the surface, zero normal
exponent = 15    # n = 0, 1, 1e4, 1e6
attenuation = 20 # fatt = 1 / (c0 + c1 d + c2 d^2)
shadow = 20      # SPEC section 14: a shadow takes each light's diffuse and specular share
pose = 20        # SPEC section 8: a posed, scaled object: world space, the normal matrix

[cases]          # each case's group
light_behind = "hard"
grazing = "hard"
light_on_surface = "hard"
camera_on_surface = "hard"
zero_normal = "hard"
n_0 = "exponent"
n_1 = "exponent"
n_1e4 = "exponent"
n_1e6 = "exponent"
several_lights = "plain"
attenuation = "attenuation"
sphere = "plain"
sun = "plain"
sun_sphere = "plain"
spot = "plain"
spot_sphere = "attenuation"
blinn = "plain"
posed = "pose"
shadow = "shadow"
sun_shadow = "shadow"
spot_shadow = "shadow"
"""


@dataclass(frozen=True)
class Rubric:
    """Weights that turn a check into a score of 0 to 100.

    The score is ``100 * wmean_term wmean_shading wmean_light wmean_group mean_case
    pass``: each level a weighted mean over the entries below it with a positive weight
    and at least one case (so a light type without an attenuation case is not
    penalised for it).

    Parameters
    ----------
    terms, shadings, lights, groups : mapping of str to float
        Weights per lighting term (``scene.TERMS``), shading (``check.SHADINGS``), light
        type (``check.LIGHT_TYPES``'s values) and hard-case group (any names).
    cases : mapping of str to str
        Each case of ``check.CASES`` -> its group.

    Raises
    ------
    ValueError
        An unknown term, shading, light type or case, a case without a group or in an
        unknown one, a weight that is negative or not finite, or weights that leave
        nothing to score.

    Examples
    --------
    >>> rubric = Rubric.load()
    >>> rubric.score({})
    0.0
    """

    terms: Mapping[str, float]
    shadings: Mapping[str, float]
    lights: Mapping[str, float]
    groups: Mapping[str, float]
    cases: Mapping[str, str]

    def __post_init__(self) -> None:
        known = {"terms": TERMS, "shadings": SHADINGS, "lights": ("point", "sun", "spot")}
        for table, names in {**known, "groups": tuple(self.groups)}.items():
            weights = getattr(self, table)
            for name, w in weights.items():
                if name not in names:
                    raise ValueError(f"rubric [{table}]: unknown {name!r} ({', '.join(names)})")
                if not isinstance(w, int | float) or not math.isfinite(w) or w < 0:
                    raise ValueError(f"rubric [{table}] {name}: expected a weight >= 0, got {w!r}")
            if not any(w > 0 for w in weights.values()):
                raise ValueError(f"rubric [{table}]: no positive weight")
        for case, group in self.cases.items():
            if case not in CASES:
                raise ValueError(f"rubric [cases]: unknown case {case!r}")
            if group not in self.groups:
                raise ValueError(f"rubric [cases] {case}: unknown group {group!r}")
        missing = [c for c in CASES if c not in self.cases]
        if missing:
            raise ValueError(f"rubric [cases]: no group for {', '.join(missing)}")

    @classmethod
    def load(cls, path: str | Path | None = None) -> Rubric:
        """The default rubric, or one from a TOML or JSON file.

        A file's tables replace the default's tables of the same name (``[terms]`` alone
        changes only the terms' weights); ``[cases]`` entries are merged into the
        default's.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            A ``.toml`` or ``.json`` file (default: ``DEFAULT_RUBRIC``).

        Returns
        -------
        Rubric

        Raises
        ------
        ValueError
            No such file, a file that does not parse, or a rubric ``Rubric`` refuses.
        """
        tables: dict[str, Any] = tomllib.loads(DEFAULT_RUBRIC)
        if path is not None:
            path = Path(path)
            if not path.is_file():
                raise ValueError(f"rubric: no such file: {path}")
            try:
                text = path.read_text()
                mine = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
            except (ValueError, UnicodeDecodeError) as exc:
                raise ValueError(f"rubric: {path} does not parse: {exc}") from None
            if not isinstance(mine, dict):
                raise ValueError(f"rubric: {path} is not a table of tables")
            unknown = [k for k in mine if k not in tables]
            if unknown or not all(isinstance(v, dict) for v in mine.values()):
                raise ValueError(
                    f"rubric: {path}: expected tables {', '.join(tables)}, got {', '.join(mine)}"
                )
            cases = {**tables["cases"], **mine.pop("cases", {})}
            tables = {**tables, **mine, "cases": cases}
        return cls(**{k: dict(v) for k, v in tables.items()})

    def score(self, cells: Mapping[tuple[str, str, str], bool]) -> float:
        """The score of a check's cells.

        Parameters
        ----------
        cells : mapping of (str, str, str) to bool
            ``(case, shading, term)`` -> whether it passes; cells not given are not
            scored.

        Returns
        -------
        float
            0 to 100, to one decimal; 0 when no cell is given.
        """

        def wmean(pairs: Iterable[tuple[float, float | None]]) -> float | None:
            kept = [(w, v) for w, v in pairs if v is not None and w > 0]
            total = sum(w for w, _ in kept)
            return sum(w * v for w, v in kept) / total if total > 0 else None

        def group(g: str, light: str, shading: str, term: str) -> float | None:
            got = [
                cells[(c, shading, term)]
                for c in CASES
                if LIGHT_TYPES[c] == light and self.cases[c] == g and (c, shading, term) in cells
            ]
            return sum(got) / len(got) if got else None

        value = wmean(
            (wt, wmean(
                (ws, wmean(
                    (wl, wmean((wg, group(g, light, s, t)) for g, wg in self.groups.items()))
                    for light, wl in self.lights.items()
                ))
                for s, ws in self.shadings.items()
            ))
            for t, wt in self.terms.items()
        )  # fmt: skip
        return 0.0 if value is None else round(100.0 * value, 1)


@dataclass(frozen=True)
class Job:
    """One check for a worker to run; plain data, so it crosses to a spawned process.

    Parameters
    ----------
    student : str
        The student's name.
    path : str or None
        The student's GLSL file; None when the student has none (``message`` says why).
    functions : tuple of str, optional
        Take only these functions of the file (default: every one it defines).
    numpy : tuple of str
        ``module:function`` specs of the NumPy functions to match (model.load_function).
    reference : str, optional
        A ``.py`` file of the instructor's NumPy functions (``load_reference``), applied
        after ``numpy``.
    report : str, optional
        A folder for the check's HTML report.
    grade : bool
        Score it by ``rubric`` (per-term renders of failing cases) rather than run the
        check's own diagnosis (each function on its own).
    rubric : Rubric, optional
        Default ``Rubric.load()``.
    tolerance : Tolerance
    message : str
        Why ``path`` is None.
    """

    student: str
    path: str | None
    functions: tuple[str, ...] | None = None
    numpy: tuple[str, ...] = ()
    reference: str | None = None
    report: str | None = None
    grade: bool = True
    rubric: Rubric | None = None
    tolerance: Tolerance = field(default_factory=Tolerance)
    message: str = ""


@dataclass
class StudentGrade:
    """One student's grade: the row ``write_json`` and ``write_csv`` write.

    Attributes
    ----------
    student : str
    status : str
        One of ``STATUSES``.
    score : float
        0 to 100 (0 unless graded).
    mistakes : list of str
        The names of the known mistakes (glshade.mistakes) the failing images match.
    todo : list of str
        Functions whose body still holds a TODO.
    failed : list of str
        The failing ``case/shading`` keys.
    message : str
        The compile error, or what timed out or crashed; empty when graded.
    seconds : float
        Wall time, the worker's start-up excluded.
    """

    student: str
    status: str
    score: float = 0.0
    mistakes: list[str] = field(default_factory=list)
    todo: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    message: str = ""
    seconds: float = 0.0


def load_reference(path: str | Path) -> dict[str, Callable[..., Any]]:
    """The instructor's NumPy functions: those of a ``.py`` file named as lighting's.

    Parameters
    ----------
    path : str or pathlib.Path
        A Python file defining some of ``model.NUMPY_FUNCTIONS`` (e.g. its own
        ``specular_light``).

    Returns
    -------
    dict of str to callable
        As ``ShadingModel(numpy=...)`` takes them.

    Raises
    ------
    ValueError
        No such file, or a file that defines none of them.
    """
    from .model import load_function

    path = Path(path)
    if path.suffix != ".py" or not path.is_file():
        raise ValueError(f"reference: expected a .py file of NumPy functions, got {path}")
    text = path.read_text()
    found: dict[str, Callable[..., Any]] = {}
    for name in NUMPY_FUNCTIONS:
        if f"def {name}" in text or f"{name} =" in text:
            try:
                found.update([load_function(f"{path}:{name}")])
            except ValueError:
                continue
    if not found:
        raise ValueError(
            f"reference: {path} defines none of lighting's functions ({', '.join(NUMPY_FUNCTIONS)})"
        )
    return found


_LOADED: dict[tuple[Any, ...], dict[str, Callable[..., Any]]] = {}  # a worker's NumPy
_CACHE: dict[Any, Any] = {}  # a worker's reference images, student to student


def _numpy(job: Job) -> dict[str, Callable[..., Any]]:
    """The job's NumPy functions, loaded once per worker (the same objects each job, so
    the reference's images cached for one student serve the next)."""
    from .model import load_function

    key = (job.numpy, job.reference)
    if key not in _LOADED:
        numpy = dict(load_function(spec) for spec in job.numpy)
        if job.reference is not None:
            numpy.update(load_reference(job.reference))
        _LOADED[key] = numpy
    return _LOADED[key]


def _grade(job: Job, renderer: Any) -> StudentGrade:
    """Run ``job`` on ``renderer``, in a worker (or in-process, for tests)."""
    t0 = time.perf_counter()
    done = StudentGrade(job.student, "compile_error", message=job.message)
    if job.path is None:
        return done
    try:
        model = ShadingModel.from_file(job.path, job.functions, _numpy(job))
        model.chosen()
    except (ValueError, UnicodeDecodeError) as exc:
        done.message = str(exc)
        return done
    result = run_check(model, renderer, job.tolerance, diagnose_failures=False, cache=_CACHE)
    done.seconds = time.perf_counter() - t0
    if result.error is not None:
        done.message = result.error.strip()
        if job.report is not None:
            write_report(result, job.report)
        return done
    cells = _cells(result, renderer, model, job.tolerance)
    if not result.passed:
        result.todo = _todo_functions(model, model.source())
        if not result.todo:
            result.mistake = diagnose(result.results, dict(model.numpy), _CACHE)
    if job.report is not None:
        write_report(result, job.report)
    rubric = job.rubric or Rubric.load()
    done.status, done.message = "graded", result.precision or ""
    done.score = rubric.score(cells)
    done.mistakes = [result.mistake[0]] if result.mistake else []
    done.todo = list(result.todo)
    done.failed = [r.key for r in result.results if not r.passed]
    done.seconds = time.perf_counter() - t0
    return done


def _cells(
    result: CheckResult, renderer: Any, model: ShadingModel, tol: Tolerance
) -> dict[tuple[str, str, str], bool]:
    """(case, shading, term) -> passes: a failed case's terms rendered one at a time."""
    gpu, ref = _gpu(renderer, model), _reference(model, cache=_CACHE)
    cells: dict[tuple[str, str, str], bool] = {}
    scenes: dict[str, Any] = {}
    for r in result.results:
        if r.passed:
            cells.update({(r.case, r.shading, t): True for t in TERMS})
            continue
        build, options = CASES[r.case]
        scene = scenes.setdefault(r.case, build())
        alone = {}
        for t in TERMS:
            opts = make_options(None, shading=r.shading, terms=(t,), **options)
            alone[t] = _compare(gpu(scene, opts), ref(scene, opts), tol)[0]
        if all(alone.values()):  # the sum fails, no term alone does: all of them fail
            alone = dict.fromkeys(TERMS, False)
        cells.update({(r.case, r.shading, t): ok for t, ok in alone.items()})
    return cells


def _crash_message(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}"
    if "must not be empty" in str(exc):
        return (
            "the compiled program lost its outputs: the compiler removed code that never "
            f"ends (a runaway loop?), or a function that never returns ({text})"
        )
    if isinstance(exc, MemoryError):
        return f"out of memory under the worker's limit ({text})"
    return text


def _serve(fd: int, memory: int | None, platform: str | None) -> None:
    """A worker's main: limits, one context, then jobs until None (or a crash).

    Parameters
    ----------
    fd : int
        The socket to the parent (a multiprocessing Connection).
    memory : int or None
        MiB of address space.
    platform : str or None
        The GL platform.

    Returns
    -------
    None
    """
    import resource
    from multiprocessing.connection import Connection

    conn = Connection(fd)
    try:  # Linux: die with the parent, so a hung worker never outlives the grading
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if memory is not None:
        limit = memory * 2**20
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        if hard != resource.RLIM_INFINITY:
            limit = min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        from .backends import make_gl

        renderer = make_gl(**({"platform": platform} if platform else {}))
    except Exception as exc:  # no context: the parent says so
        conn.send(("no_context", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", None))
    try:
        while True:
            job = conn.recv()
            if job is None:
                break
            try:
                if job.grade:
                    conn.send(("done", _grade(job, renderer)))
                else:
                    conn.send(("done", _check(job, renderer)))
            except BaseException as exc:  # the student's: report it, then end this worker
                conn.send(("crash", _crash_message(exc)))
                break
    finally:
        renderer.release()


def _check(job: Job, renderer: Any) -> CheckResult:
    assert job.path is not None
    model = ShadingModel.from_file(job.path, job.functions, _numpy(job))
    result = run_check(model, renderer, job.tolerance, report=job.report)
    for r in result.results:
        r.images = None  # written in the report already; not worth sending back
    return result


class Worker:
    """A process with its own OpenGL context, running jobs one at a time under limits.

    A fresh interpreter (no GL state of the parent is inherited, and the parent's main
    script is not run again, as multiprocessing's spawn would); its address space
    limited to ``memory`` MiB (``resource.setrlimit``). A job past its time limit, or one
    that kills or breaks the process, ends the process; the next job starts a new one.

    Parameters
    ----------
    memory : int, optional
        MiB of address space (default ``MEMORY``; None: no limit).
    platform : str, optional
        The GL platform (``Renderer``'s ``platform``).
    threads : int, optional
        llvmpipe's raster threads (``LP_NUM_THREADS``) unless set already.

    Examples
    --------
    A worker process that grades one student's file (not run as a doc test: it needs
    the student's file)::

        worker = Worker()
        status, payload, seconds = worker.run(Job("ann", "ann.glsl"), timeout=30)
    """

    def __init__(
        self, memory: int | None = MEMORY, platform: str | None = None, threads: int | None = None
    ) -> None:
        self.memory, self.platform, self.threads = memory, platform, threads
        self.process: Any = None
        self.conn: Any = None

    def _start(self) -> None:
        import socket
        import subprocess
        import sys
        from multiprocessing.connection import Connection

        from .gl.context import GLContextError

        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)  # this glshade, not another
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        if self.threads is not None:
            env.setdefault("LP_NUM_THREADS", str(self.threads))  # llvmpipe's raster threads
        code = (
            "import sys; from glshade.grade import _serve; "
            f"_serve({theirs.fileno()}, {self.memory!r}, {self.platform!r})"
        )
        self.process = subprocess.Popen(
            [sys.executable, "-c", code],
            pass_fds=(theirs.fileno(),),
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        theirs.close()
        self.conn = Connection(ours.detach())
        if not self.conn.poll(START_TIMEOUT):
            self.close()
            raise GLContextError(f"a grading worker did not start in {START_TIMEOUT:g} s")
        try:
            kind, message = self.conn.recv()
        except (EOFError, OSError):
            kind, message = "no_context", f"the worker died starting ({self._why()})"
        if kind != "ready":
            self.close()
            limit = (
                f" (under its memory limit of {self.memory} MiB: a GPU driver may reserve "
                "more address space; try --memory 0)"
                if self.memory
                else ""
            )
            raise GLContextError(
                f"a grading worker could not make an OpenGL context: {message}{limit}"
            )

    def _why(self) -> str:
        """How the process ended: a signal's name or the exit status."""
        try:
            code = self.process.wait(5)
        except Exception:
            return "still running"
        return f"signal {signal.Signals(-code).name}" if code < 0 else f"exit {code}"

    def run(self, job: Job, timeout: float) -> tuple[str, Any, float]:
        """Run one job within ``timeout`` seconds.

        Parameters
        ----------
        job : Job
        timeout : float
            Seconds the job may take, the worker's start-up excluded.

        Returns
        -------
        (str, object, float)
            ``("done", StudentGrade or CheckResult, s)``, or ``("timeout", message, s)``
            or ``("crash", message, s)``.

        Raises
        ------
        GLContextError
            A new worker that cannot make a context.
        """
        if self.process is None or self.process.poll() is not None:
            self.close()
            self._start()
        t0 = time.perf_counter()
        self.conn.send(job)
        if not self.conn.poll(timeout):
            self.close()
            return "timeout", f"past the time limit of {timeout:g} s", time.perf_counter() - t0
        try:
            kind, payload = self.conn.recv()
        except (EOFError, OSError):
            why = self._why()
            self.close()
            limit = f"; memory limit {self.memory} MiB" if self.memory else ""
            return "crash", f"the worker process died ({why}{limit})", time.perf_counter() - t0
        if kind != "done":
            self.close()
        return kind, payload, time.perf_counter() - t0

    def close(self) -> None:
        """End the process (asked, then killed after a second), if there is one.

        Returns
        -------
        None
        """
        import subprocess

        if self.process is not None:
            if self.process.poll() is None and self.conn is not None:
                try:
                    self.conn.send(None)
                    self.process.wait(1)
                except (OSError, ValueError, subprocess.TimeoutExpired):
                    pass
            if self.process.poll() is None:
                self.process.kill()
                self.process.wait(5)
            self.process = None
        if self.conn is not None:
            self.conn.close()
            self.conn = None


def find_students(folder: str | Path) -> list[tuple[str, Path | None, str]]:
    """The students of a folder: each ``.glsl`` file, and each subfolder.

    Parameters
    ----------
    folder : str or pathlib.Path

    Returns
    -------
    list of (str, pathlib.Path or None, str)
        Name, GLSL file (None when a subfolder holds none, or several and no
        ``lighting.glsl``) and why it is None; sorted by name.

    Raises
    ------
    ValueError
        No such folder.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"folder: no such folder: {folder}")
    out: list[tuple[str, Path | None, str]] = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith("."):
            continue
        if entry.is_file() and entry.suffix == ".glsl":
            out.append((entry.name, entry, ""))
        elif entry.is_dir():
            files = sorted(p for p in entry.glob("*.glsl") if p.is_file())
            own = entry / "lighting.glsl"
            if own.is_file():
                out.append((entry.name, own, ""))
            elif len(files) == 1:
                out.append((entry.name, files[0], ""))
            else:
                why = "several .glsl files and no lighting.glsl" if files else "no .glsl file"
                out.append((entry.name, None, f"{entry.name}/: {why}"))
    return out


def grade_folder(
    folder: str | Path,
    rubric: Rubric | None = None,
    reference: str | Path | None = None,
    functions: Sequence[str] | None = None,
    workers: int | None = None,
    timeout: float = TIMEOUT,
    memory: int | None = MEMORY,
    report: str | Path | None = None,
    platform: str | None = None,
    progress: Callable[[StudentGrade], None] | None = None,
) -> list[StudentGrade]:
    """Grade every student of a folder, each in a worker process with limits.

    Parameters
    ----------
    folder : str or pathlib.Path
        One student per ``.glsl`` file or subfolder (``find_students``).
    rubric : Rubric, optional
        Default ``Rubric.load()``.
    reference : str or pathlib.Path, optional
        The instructor's NumPy functions (``load_reference``); default glshade's model.
    functions : sequence of str, optional
        Take only these functions of each file.
    workers : int, optional
        Worker processes (default: 2, or 1 on one core).
    timeout : float
        Seconds per student.
    memory : int, optional
        MiB of address space per worker; None: no limit.
    report : str or pathlib.Path, optional
        A folder for one HTML report per student (``report/<student>/index.html``).
    platform : str, optional
        The GL platform.
    progress : callable, optional
        Called with each student's grade as it ends.

    Returns
    -------
    list of StudentGrade
        In ``find_students``'s order.

    Raises
    ------
    ValueError
        No such folder, no students in it, or a reference that does not load.
    GLContextError
        No worker can make an OpenGL context.
    """
    students = find_students(folder)
    if not students:
        raise ValueError(f"folder: {folder} holds no .glsl file and no subfolder")
    if reference is not None:
        load_reference(reference)  # its errors now, not once per student
    rubric = rubric or Rubric.load()
    n = workers or min(2, os.cpu_count() or 1)
    threads = 1 if n > 1 else None
    jobs: queue.Queue[tuple[int, Job]] = queue.Queue()
    for i, (name, path, why) in enumerate(students):
        jobs.put(
            (
                i,
                Job(
                    name,
                    None if path is None else str(path),
                    None if functions is None else tuple(functions),
                    reference=None if reference is None else str(reference),
                    report=None if report is None else str(Path(report) / name),
                    rubric=rubric,
                    message=why,
                ),
            )
        )
    grades: list[StudentGrade | None] = [None] * len(students)
    errors: list[BaseException] = []
    lock = threading.Lock()

    def serve() -> None:
        worker = Worker(memory, platform, threads)
        try:
            while not errors:
                try:
                    i, job = jobs.get_nowait()
                except queue.Empty:
                    return
                if job.path is None:
                    grade = StudentGrade(job.student, "compile_error", message=job.message)
                else:
                    kind, payload, seconds = worker.run(job, timeout)
                    grade = (
                        payload
                        if kind == "done"
                        else StudentGrade(job.student, kind, message=payload, seconds=seconds)
                    )
                grades[i] = grade
                if progress is not None:
                    with lock:
                        progress(grade)
        except BaseException as exc:  # no context: stop every thread
            errors.append(exc)
        finally:
            worker.close()

    pool = [threading.Thread(target=serve, daemon=True) for _ in range(min(n, len(students)))]
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    if errors:
        raise errors[0]
    return [g for g in grades if g is not None]


def _row(grade: StudentGrade) -> dict[str, Any]:
    row = asdict(grade)
    row["seconds"] = round(grade.seconds, 3)
    return row


def write_json(grades: Sequence[StudentGrade], path: str | Path) -> Path:
    """Write the grades as a JSON list, one object per student.

    Parameters
    ----------
    grades : sequence of StudentGrade
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
        ``path``; each object holds ``student``, ``status``, ``score``, ``mistakes``,
        ``todo``, ``failed``, ``message`` and ``seconds``.
    """
    text = json.dumps([_row(g) for g in grades], indent=2) + "\n"
    return write_text(path, text)


def write_csv(grades: Sequence[StudentGrade], path: str | Path) -> Path:
    """Write the grades as CSV: one row per student, lists joined by ``;``.

    Parameters
    ----------
    grades : sequence of StudentGrade
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
        ``path``; columns ``student, status, score, mistakes, todo, failed, message,
        seconds``.
    """
    out = io.StringIO()
    names = [f for f in StudentGrade.__dataclass_fields__]
    writer = csv.DictWriter(out, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for g in grades:
        row = _row(g)
        writer.writerow({k: ";".join(v) if isinstance(v, list) else v for k, v in row.items()})
    text = out.getvalue()
    return write_text(path, text)


def check_isolated(
    job: Job, timeout: float = TIMEOUT, memory: int | None = MEMORY, platform: str | None = None
) -> tuple[str, Any]:
    """``check.run_check`` of one file in a worker process, within a time and a memory limit.

    Parameters
    ----------
    job : Job
        With ``grade=False``.
    timeout : float
        Seconds.
    memory : int, optional
        MiB of address space; None: no limit.
    platform : str, optional
        The GL platform.

    Returns
    -------
    (str, object)
        ``("done", CheckResult)`` (images dropped: they are in the report), or
        ``("timeout", message)`` or ``("crash", message)``.

    Raises
    ------
    GLContextError
        The worker cannot make an OpenGL context.
    """
    worker = Worker(memory, platform)
    try:
        kind, payload, _ = worker.run(replace(job, grade=False), timeout)
    finally:
        worker.close()
    return kind, payload

"""The glshade command's manners: --version, python -m glshade, a closed pipe, help text,
sizes as width x height, glshade doctor, and missing extras named before any work."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

import glshade
from glshade.cli import main

COMMANDS = ("demo", "render", "batch", "bench", "parity", "shader", "doctor")


def glshade_cmd(*args: str, **kwargs) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "glshade", *args],
        capture_output=True,
        text=True,
        timeout=300,
        **kwargs,
    )


def test_version_and_python_m_glshade():
    r = glshade_cmd("--version")
    assert r.returncode == 0 and r.stdout == f"glshade {glshade.__version__}\n"
    r = glshade_cmd("--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: glshade ")
    assert all(c in r.stdout for c in COMMANDS)


@pytest.mark.parametrize("command", ("", *COMMANDS))
def test_help_is_written_for_users_and_shows_defaults(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"] if command else ["--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert "SPEC" not in text and "`" not in text  # no file users lack, no markdown
    assert not re.search(r"\b\d+x\d+\b", text)
    if command in ("render", "parity", "demo", "shader"):
        assert "(default: phong)" in text and "(default: standard)" in text
        assert "(default: None)" not in text
    if command == "bench":
        assert "(default: 256 512 1024)" in text and "(default: 5)" in text


def test_sizes_print_as_width_x_height(tmp_path, capsys):
    assert main(["render", "-o", str(tmp_path / "r.png"), "--size", "20", "36"]) == 0
    assert " 36 x 20 " in capsys.readouterr().out  # 20 rows, 36 columns
    from PIL import Image as PILImage

    assert PILImage.open(tmp_path / "r.png").size == (36, 20)  # Pillow's (width, height)


def test_the_demo_at_a_wide_size_is_framed_not_stretched(tmp_path):
    # the sphere stays round: as wide as it is tall in the 20 x 60 image
    out = tmp_path / "wide.npy"
    assert (
        main(["render", "-o", str(tmp_path / "w.png"), "--mask", str(out), "--size", "20", "60"])
        == 0
    )
    mask = np.load(out)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    height, width = rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1
    assert abs(width - height) <= 1, (width, height)


def test_a_closed_pipe_ends_quietly():
    # the shell pipeline of the issue: head reads one line and goes
    r = subprocess.run(
        f"{sys.executable} -m glshade shader | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout == "// ---- vertex shader (phong) ----\n"
    # and deterministically: a pipe whose reader has already gone
    read, write = os.pipe()
    os.close(read)
    p = subprocess.run(
        [sys.executable, "-m", "glshade", "shader"],
        stdout=write,
        stderr=subprocess.PIPE,
        text=True,
        timeout=300,
    )
    os.close(write)
    assert p.stderr == "" and p.returncode == 141  # 128 + SIGPIPE, as a C tool's


def test_doctor_reports_backends_versions_and_limits():
    r = glshade_cmd("doctor")
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert re.search(r"^EGL: \d+ device\(s\)$", out, re.MULTILINE)
    assert re.search(r"^  device 0: ", out, re.MULTILINE)
    assert out.count("GL version    ") == out.count("test render") >= 2  # EGL and OSMesa
    assert re.search(r"max size      \d+ x \d+ pixels", out)
    assert re.search(r"max samples   \d+", out)
    assert "test render   32 x 32" in out and out.rstrip().endswith("working context(s)")


def test_doctor_says_what_to_install_when_a_backend_is_missing():
    env = dict(os.environ, GLSHADE_OSMESA_LIBRARY="/nonexistent/libOSMesa.so")
    r = glshade_cmd("doctor", env=env)
    assert r.returncode == 0  # EGL still works
    osmesa = r.stdout.partition("\nOSMesa:\n")[2]
    assert "not working: libOSMesa could not be loaded" in osmesa
    assert "apt-get install libosmesa6" in osmesa
    assert "1 working context(s)" in r.stdout


BLOCK = "import sys; sys.modules[{name!r}] = None; from glshade.cli import main; "


def test_bench_without_its_extra_says_which_and_does_no_work(tmp_path):
    out = tmp_path / "bench"
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            BLOCK.format(name="matplotlib") + f"sys.exit(main(['bench', '--out', {str(out)!r}]))",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2
    assert "pip install 'glshade[bench]'" in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == "" and not out.exists()


def test_batch_on_ray_without_its_extra_says_which_and_does_no_work(tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text('{"id": "a", "scene": "demo", "size": [8, 8], "output": "out/{view}"}\n')
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            BLOCK.format(name="ray")
            + f"sys.exit(main(['batch', {str(jobs)!r}, '--engine', 'ray']))",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert r.returncode == 2
    assert "pip install 'glshade[ray]'" in r.stderr and "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["jobs.jsonl"]  # no results, no frames


def test_a_failed_context_points_to_doctor(tmp_path):
    env = dict(os.environ, GLSHADE_OSMESA_LIBRARY="/nonexistent/libOSMesa.so")
    r = glshade_cmd("render", "-o", str(tmp_path / "x.png"), "--platform", "osmesa", env=env)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "apt-get install libosmesa6" in r.stderr and "glshade doctor" in r.stderr
    assert not (tmp_path / "x.png").exists()


def test_up_y_frames_a_y_up_mesh_standing(tmp_path):
    from glshade.demo import icosphere

    v, f = icosphere(2)
    v = v * [0.3, 1.0, 0.3]  # a spindle along y, as a y-up file would stand
    obj = tmp_path / "spindle.obj"
    obj.write_text(
        "".join(f"v {a} {b} {c}\n" for a, b, c in v)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)
    )
    sizes = {}
    for up in ("z", "y"):
        out = tmp_path / f"{up}.npy"
        args = [
            str(obj),
            "-o",
            str(tmp_path / f"{up}.png"),
            "--mask",
            str(out),
            "--size",
            "48",
            "48",
        ]
        assert main(["render", *args, "--up", up]) == 0
        mask = np.load(out)
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        sizes[up] = (rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1)
    assert sizes["y"][0] > 2 * sizes["y"][1]  # seen from +z: standing
    # seen from -y, a little above: nearly end-on, much less tall for its width
    assert sizes["z"][0] / sizes["z"][1] < 0.6 * sizes["y"][0] / sizes["y"][1], sizes


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--size", "0", "64"], "--size: ROWS and COLS must be >= 1, got 0 64"),
        (["--fov", "200"], r"--fov: must be in \(0, 180\) degrees, got 200"),
        (["--sun", "0", "0", "0"], r"--sun \(number 1\): direction: must be a nonzero vector"),
        (["--light", "1", "2", "3", "--light", "nan", "2", "3"], r"--light \(number 2\): position"),
        (["--spot", *"0 0 5 0 0 -1 30 20".split()], r"--spot \(number 1\): inner: "),
        (["--no-lights", "--light", "1", "2", "3"], "--no-lights: given with --light"),
    ],
)
def test_bad_scene_flags_are_named(tmp_path, capsys, flags, message):
    assert main(["render", "-o", str(tmp_path / "x.png"), *flags]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "x.png").exists()


def test_render_with_a_budget_prints_its_split(tmp_path, capsys, split_always):
    out = tmp_path / "b.png"
    assert main(["render", "-o", str(out), "--size", "64", "64", "--max-error", "0.0039"]) == 0
    split = glshade.render(glshade.demo_scene(64, 64), max_error=0.0039).info["split"]
    n = split["triangles_phong"]
    assert f"max_error 0.0039: {n} of 320 triangles Phong" in capsys.readouterr().out
    assert 0 < n < 320
    with pytest.raises(SystemExit):  # argparse: not a number
        main(["render", "-o", str(out), "--max-error", "lots"])


def test_weld_smooths_a_mesh_split_along_seams(tmp_path):
    from glshade.demo import icosphere

    v, f = icosphere(2)

    def write(name, vertices, faces):
        path = tmp_path / name
        path.write_text(
            "".join(f"v {a:.17g} {b:.17g} {c:.17g}\n" for a, b, c in vertices)
            + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
        )
        return path

    split = write("split.obj", v[f].reshape(-1, 3), np.arange(3 * len(f)).reshape(-1, 3))
    shared = write("shared.obj", v, f)  # every corner its own vertex above; shared here

    def render(path, *flags):
        out = tmp_path / "c.npy"
        args = [str(path), "-o", str(tmp_path / "x.png"), "--float", str(out), *flags]
        assert main(["render", *args, "--size", "64", "64"]) == 0
        return np.load(out)

    smooth = render(shared)
    assert np.abs(render(split, "--weld") - smooth).max() < 1e-5  # welded: smooth again
    assert np.abs(render(split) - smooth).max() > 0.05  # split: faceted


def test_overrides_keep_the_textures_and_coordinates_they_do_not_replace(tmp_path):
    from glshade.demo import write_textured_glb

    glb = tmp_path / "spheres.glb"
    write_textured_glb(glb)
    scene = glshade.load_scene(glb, size=(48, 48))
    assert any(o.material.kd_map is not None for o in scene.items)

    def render(*flags):
        out = tmp_path / "c.npy"
        args = [str(glb), "-o", str(tmp_path / "x.png"), "--float", str(out), *flags]
        assert main(["render", *args, "--size", "48", "48"]) == 0
        return np.load(out)

    want = glshade.render(
        scene.replace(
            objects=[
                glshade.Object(
                    o.mesh, o.pose, glshade.loaders.override_material(o.material, ncoeff=8)
                )
                for o in scene.items
            ]
        )
    ).color
    assert np.abs(render("--ncoeff", "8") - want).max() < 1e-6  # the texture is still there
    assert np.abs(render("--ncoeff", "8", "--normals", "area") - want).max() < 1e-4


def test_render_writes_png_only(tmp_path, capsys):
    assert main(["render", "-o", str(tmp_path / "e.jpg")]) == 2
    assert "--out: glshade render writes a PNG: give a .png name" in capsys.readouterr().err
    assert not (tmp_path / "e.jpg").exists()


# -- writing: only regular files are replaced; errors name the path given -------------------


def test_a_fifo_as_an_output_is_written_to_not_replaced(tmp_path):
    # the rename of the temporary file replaced the FIFO (as root: /dev/null itself)
    import stat
    import threading

    fifo = tmp_path / "depth.fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    assert main(["render", "-o", str(tmp_path / "r.png"), "--size", "8", "8",
                 "--depth", str(fifo)]) == 0  # fmt: skip
    reader.join(timeout=60)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode), "the FIFO was replaced by a file"
    assert got and got[0].startswith(b"\x93NUMPY"), "the reader got no .npy"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def null_device(folder) -> str:
    """A null device of the test's own when it may make one (root), else /dev/null: the
    failure this guards against renamed a file over the device node."""
    import stat

    try:
        path = folder / "null"
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        with open(path, "wb") as fh:  # a filesystem mounted nodev refuses to open it
            fh.write(b"")
        return str(path)
    except OSError:
        return os.devnull


def test_a_device_as_an_output_stays_a_device(tmp_path):
    import stat

    device = null_device(tmp_path)
    before = os.stat(device)
    assert main(["render", "-o", str(tmp_path / "r.png"), "--size", "8", "8",
                 "--depth", device, "--mask", device]) == 0  # fmt: skip
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino
    folder = os.path.dirname(device)
    assert not [p for p in os.listdir(folder) if p.startswith(".null.")]  # no temporary left


@pytest.mark.parametrize("which", ["-o", "--depth"])
def test_a_folder_as_an_output_is_bad_input_naming_it(tmp_path, capsys, which):
    folder = tmp_path / ("out.png" if which == "-o" else "d.npy")
    folder.mkdir()
    out = [] if which == "-o" else ["-o", str(tmp_path / "r.png")]
    assert main(["render", *out, which, str(folder), "--size", "8", "8"]) == 2
    err = capsys.readouterr().err
    assert f"{folder}: is a directory; give the name of a file" in err, err
    assert "Traceback" not in err


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_a_write_error_names_the_path_given_and_exits_1(capsys):
    assert main(["render", "-o", "/proc/r.png", "--size", "8", "8"]) == 1
    err = capsys.readouterr().err
    assert "/proc/r.png: could not be written (" in err, err
    assert ".r.png." not in err and "Traceback" not in err  # not the temporary file's name


# -- no tracebacks: a closed or full stdout, a file for a folder -----------------------------


@pytest.mark.parametrize("command", ["render", "shader", "batch"])
def test_a_closed_stdout_is_said_not_a_traceback(tmp_path, command):
    # Python starts with sys.stdout None: was AttributeError: 'NoneType' ... 'flush'
    args = {
        "render": ["render", "-o", str(tmp_path / "r.png"), "--size", "8", "8"],
        "shader": ["shader"],
        "batch": ["batch", str(tmp_path / "jobs.jsonl"), "--dry-run"],
    }[command]
    (tmp_path / "jobs.jsonl").write_text('{"scene": "demo", "size": [8, 8]}\n')
    r = subprocess.run([sys.executable, "-m", "glshade", *args], stderr=subprocess.PIPE,
                       text=True, timeout=300, preexec_fn=lambda: os.close(1))  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert f"glshade {command}: stdout is closed" in r.stderr


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("command", ["shader", "render"])
def test_stdout_on_a_full_disk_is_said_not_a_traceback(tmp_path, command):
    args = ["shader"] if command == "shader" else ["render", "-o", str(tmp_path / "r.png")]
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "glshade", *args], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert r.stderr == f"glshade {command}: could not write to stdout (No space left on device)\n"


def test_exercise_init_on_a_file_is_bad_input(tmp_path, capsys):
    (tmp_path / "afile").write_text("mine\n")
    assert main(["exercise", "init", str(tmp_path / "afile")]) == 2  # was FileExistsError
    err = capsys.readouterr().err
    assert f"{tmp_path / 'afile'} exists and is not a folder" in err
    assert (tmp_path / "afile").read_text() == "mine\n"

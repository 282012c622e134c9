"""Packaging: one version, the MIT licence, py.typed, extras that match the commands, and a
user's script type-checked with mypy --strict against the installed package."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import glshade

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = Path(glshade.__file__).resolve().parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_one_version_source():
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert PYPROJECT["tool"]["hatch"]["version"]["path"] == "glshade/_version.py"
    assert glshade.__version__ == metadata.version("glshade")
    out = subprocess.run(
        [sys.executable, "-m", "glshade", "--version"], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == f"glshade {glshade.__version__}"


def test_license_is_mit_as_declared_and_shipped():
    assert PYPROJECT["project"]["license"] == "MIT"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
    sdist = PYPROJECT["tool"]["hatch"]["build"]["targets"]["sdist"]["include"]
    assert "docs" in sdist and "mkdocs.yml" in sdist  # the site builds from the sdist too


def test_the_package_is_marked_typed():
    assert (PACKAGE / "py.typed").is_file()
    assert "Typing :: Typed" in PYPROJECT["project"]["classifiers"]


def requirement_names(extra: str) -> set[str]:
    return {
        r.split(">")[0].split("[")[0] for r in PYPROJECT["project"]["optional-dependencies"][extra]
    }


def test_extras_match_the_commands():
    deps = PYPROJECT["project"]["optional-dependencies"]
    assert requirement_names("bench") == {"matplotlib"}
    assert requirement_names("ray") == {"ray"}
    assert "glshade[bench,ray,compare]" in deps["test"]  # bench, Ray and SSIM
    assert requirement_names("compare") == {"scikit-image"}
    assert {"pytest", "hypothesis", "scipy", "pyrender"} <= requirement_names("test")
    assert not {"ruff", "mypy", "ray", "matplotlib"} & {
        r.split(">")[0] for r in deps["test"] if not r.startswith("glshade[")
    }
    assert "glshade[test]" in deps["dev"] and {"ruff", "mypy"} <= requirement_names("dev")
    # the documentation site's tools: CI builds it, so the test command's set-up has them
    assert requirement_names("docs") == {"mkdocs", "mkdocs-material", "mkdocstrings"}
    assert "glshade[docs]" in deps["dev"]
    runtime = {r.split(">")[0] for r in PYPROJECT["project"]["dependencies"]}
    assert not {"matplotlib", "ray", "pytest", "ruff", "mypy", "scikit-image"} & runtime
    assert "scipy" in runtime  # glshade.prepare's connected components


def test_setup_installs_what_the_readme_commands_need():
    setup = (ROOT / "scripts" / "setup.sh").read_text()
    assert '-e ".[dev]"' in setup  # the test command: tests, lint and types, as CI runs them
    readme = (ROOT / "README.md").read_text()
    assert "bash scripts/setup.sh --tests && .venv/bin/python -m pytest" in readme


def test_setup_waits_for_the_dpkg_lock(tmp_path):
    """Each apt-get of scripts/setup.sh waits for a held lock: run with stand-ins for
    dpkg-query (nothing installed), sudo and apt-get that record their arguments."""
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    log = tmp_path / "apt.log"
    stubs = {
        "dpkg-query": "exit 1",
        "apt-get": f'echo "$*" >> {log}; exit 0',
        "sudo": 'exec "$@"',
        "id": "echo 1000",
    }
    for name, body in stubs.items():
        (bin_ / name).write_text(f"#!/bin/sh\n{body}\n")
        (bin_ / name).chmod(0o755)
    # a copy of the script whose venv step cannot run: it stops after the packages
    script = tmp_path / "scripts" / "setup.sh"
    script.parent.mkdir()
    script.write_text((ROOT / "scripts" / "setup.sh").read_text())
    env = dict(os.environ, PATH=f"{bin_}:{os.environ['PATH']}", PYTHON="false")
    subprocess.run(["bash", str(script)], cwd=tmp_path, env=env, capture_output=True, timeout=60)
    calls = log.read_text().splitlines()
    assert [c.split()[2] for c in calls] == ["update", "install"], calls
    assert all(c.startswith("-o DPkg::Lock::Timeout=300 ") for c in calls), calls


def mypy(script: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    if shutil.which("mypy") is None and not _has_module("mypy"):
        pytest.fail("mypy is not installed: pip install 'glshade[dev]'")
    env = dict(os.environ, PYTHONPATH=str(PACKAGE.parent))  # the glshade being tested
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(script)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _has_module(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


def test_a_user_script_type_checks_strictly(tmp_path):
    script = tmp_path / "user_script.py"
    shutil.copy(ROOT / "tests" / "user_script.py", script)
    r = mypy(script, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    # the check sees glshade's types: a wrong one is an error
    bad = tmp_path / "bad.py"
    bad.write_text(
        "import glshade\n"
        "image = glshade.render(glshade.demo_scene(8, 8))\n"
        "rows: str = image.shape[0]\n"
        "glshade.Renderer(platform=3)\n"
    )
    r = mypy(bad, tmp_path)
    assert r.returncode == 1
    assert (
        'bad.py:3: error: Incompatible types in assignment (expression has type "int"' in r.stdout
    )
    assert 'bad.py:4: error: Argument "platform" to "Renderer"' in r.stdout


TYPO_ERRORS = {  # line of tests/user_script_typos.py -> what mypy --strict says there
    11: 'Unexpected keyword argument "shadng" for "render"',
    12: 'Argument "shading" to "RenderOptions" has incompatible type "Literal[\'phongg\']"',
    13: 'Argument "preset" to "render_reference" has incompatible type',
    14: 'Argument "samples" to "render_uint8" of "Renderer" has incompatible type',
}


def test_misspelt_render_options_fail_strict_type_checking(tmp_path):
    script = tmp_path / "user_script_typos.py"
    shutil.copy(ROOT / "tests" / "user_script_typos.py", script)
    r = mypy(script, tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    errors = {
        int(line.split(":")[1]): line
        for line in r.stdout.splitlines()
        if line.startswith("user_script_typos.py:") and ": error: " in line
    }
    assert set(errors) == set(TYPO_ERRORS), r.stdout  # each typo, and the good line passes
    for line, message in TYPO_ERRORS.items():
        assert message in errors[line], (line, errors[line])

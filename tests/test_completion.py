"""glshade completion bash|zsh: shtab's scripts name every command and option of the parser
(derived from build_parser, not listed here), and bash's completes them."""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys

import pytest

from glshade.cli import COMPLETION_SHELLS, build_parser


def commands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def options(parser: argparse.ArgumentParser) -> set[str]:
    return {o for action in parser._actions for o in action.option_strings}


def script(shell: str) -> str:
    r = subprocess.run(
        [sys.executable, "-m", "glshade", "completion", shell],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    return r.stdout


def test_the_parser_has_the_commands_the_tests_walk():
    assert {"render", "batch", "check", "grade", "completion"} <= set(commands())
    assert "--frame-timeout" in options(commands()["batch"])


@pytest.mark.parametrize("shell", COMPLETION_SHELLS)
def test_the_script_names_every_command_and_option(shell):
    text = script(shell)
    for name, parser in commands().items():
        assert name in text, name
        missing = [o for o in options(parser) if o not in text]
        assert not missing, f"{shell}: {name}'s {missing}"
    assert "--version" in text


def test_bash_completes_every_command_and_each_commands_options(tmp_path):
    path = tmp_path / "glshade.bash"
    path.write_text(script("bash"))
    lines = [f"source {shlex.quote(str(path))}"]

    def ask(label: str, *words: str) -> None:
        line = " ".join(("glshade", *words))
        lines.extend(
            [
                f"COMP_WORDS=(glshade {' '.join(shlex.quote(w) for w in words)})",
                f"COMP_CWORD={len(words)}; COMP_LINE={shlex.quote(line)}",
                "COMP_POINT=${#COMP_LINE}; COMPREPLY=(); _shtab_glshade",
                f'echo "{label}:${{COMPREPLY[*]}}"',
            ]
        )

    ask("commands", "")
    for name in commands():
        ask(name, name, "--")
    r = subprocess.run(["bash", "-c", "\n".join(lines)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = dict(line.split(":", 1) for line in r.stdout.splitlines())
    assert set(got["commands"].split()) >= set(commands())
    for name, parser in commands().items():
        long = {o for o in options(parser) if o.startswith("--")}
        assert long <= set(got[name].split()), (name, long - set(got[name].split()))


def test_an_unknown_shell_is_refused(capsys):
    from glshade.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["completion", "fish"])
    assert exit_.value.code == 2 and "invalid choice: 'fish'" in capsys.readouterr().err

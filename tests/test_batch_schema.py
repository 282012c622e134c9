"""glshade batch --schema: the manifest's JSON Schema (draft 2020-12), generated from the
dataclasses that the parser reads jobs with (glshade.batch.schema.json_schema), so the two
cannot drift: the same keys, and the same bad jobs refused. Every job the batch tests
parse is validated too (tests/conftest.py, _batch_jobs_meet_the_schema)."""

from __future__ import annotations

import dataclasses
import json
import re
import tomllib
import typing
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from glshade.batch import schema
from glshade.batch.manifest import JobSpec, manifest_schema, parse_job, read_manifest
from glshade.cli import main
from glshade.image import write_png

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("mesh", "mat", "scene", "objects")  # a job holds exactly one


def schema_classes(cls: type = JobSpec, found: dict[str, type] | None = None) -> dict[str, type]:
    """Every dataclass the parser reaches from JobSpec, by name (from the annotations)."""
    found = {} if found is None else found
    found[cls.__name__] = cls

    def walk(tp: typing.Any) -> None:
        if dataclasses.is_dataclass(tp):
            if tp.__name__ not in found:
                schema_classes(tp, found)  # type: ignore[arg-type]
        for arg in typing.get_args(tp):
            walk(arg)

    for tp in typing.get_type_hints(cls).values():
        walk(tp)
    return found


def test_the_printed_schema_is_draft_2020_12_and_the_generated_one(capsys):
    assert main(["batch", "--schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == manifest_schema()
    assert printed["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(printed)
    assert printed["$ref"] == "#/$defs/JobSpec"
    assert main(["batch", "--schema", "toml"]) == 0
    toml = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator.check_schema(toml)
    assert toml["properties"]["job"]["items"] == {"$ref": "#/$defs/JobSpec"}


def test_batch_without_a_manifest_or_schema_is_bad_input(capsys):
    assert main(["batch"]) == 2
    assert "JOBS: give a manifest (or --schema)" in capsys.readouterr().err


def test_every_key_the_parser_reads_is_in_the_schema_and_no_other():
    defs = manifest_schema()["$defs"]
    classes = schema_classes()
    assert set(defs) == set(classes) and len(classes) >= 8
    for name, cls in classes.items():
        fields = [f.name for f in dataclasses.fields(cls) if f.init]
        assert list(defs[name]["properties"]) == fields, name
        assert defs[name]["additionalProperties"] is False
        required = [
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        ]
        assert defs[name].get("required", []) == required, name


@pytest.mark.parametrize("name", sorted(schema_classes()))
def test_the_parser_knows_each_schema_key_and_refuses_any_other(name):
    """Asked of the parser itself: each key of the schema is one it reads (a wrong value
    there is a type error, not an unknown key), and a key beside them is unknown."""
    cls = schema_classes()[name]
    for key in manifest_schema()["$defs"][name]["properties"]:
        try:
            schema.read(cls, {key: {"not": "a valid value"}}, "x")
        except ValueError as exc:
            assert not str(exc).startswith(f"x.{key}: unknown key"), (name, key, exc)
    with pytest.raises(ValueError, match=r"^x\.zz_not_a_key: unknown key"):
        schema.read(cls, {"zz_not_a_key": 1}, "x")


# bad jobs: the parser refuses each, and so does the schema
BAD = {
    "unknown key": {"scene": "demo", "shadng": "phong"},
    "unknown nested key": {
        "scene": "demo",
        "camera": {"intrinsics": {"fx": 1, "fy": 1, "cx": 0, "cyy": 0}},
    },
    "unknown object key": {"objects": [{"mesh": "a.ply", "colour": [1, 0, 0]}]},
    "string for a pair": {"scene": "demo", "size": "512"},
    "two numbers for three": {"scene": "demo", "ambient": [1, 2]},
    "four numbers for three": {"scene": "demo", "background": [1, 2, 3, 4]},
    "boolean for an integer": {"scene": "demo", "png_level": True},
    "boolean for a number": {"scene": "demo", "material": {"ncoeff": False}},
    "fraction for an integer": {"scene": "demo", "samples": 2.5},
    "unknown layout": {"scene": "demo", "layout": "xml"},
    "unknown scene": {"scene": "dino"},
    "unknown shading": {"scene": "demo", "shading": "phongg"},
    "unknown sample count": {"scene": "demo", "samples": 3},
    "unknown cull": {"scene": "demo", "cull": "front"},
    "orbit without views": {"scene": "demo", "cameras": {"orbit": {"fov": 30}}},
    "elevation of three": {
        "scene": "demo",
        "cameras": {"orbit": {"views": 2, "elevation": [1, 2, 3]}},
    },
    "light position a string": {"scene": "demo", "lights": [{"position": "up"}]},
    "unknown light type": {"scene": "demo", "lights": [{"type": "area", "position": [0, 0, 1]}]},
    "unknown format": {"scene": "demo", "formats": ["tiff"]},
    "mesh a number": {"objects": [{"mesh": 3}]},
    "id a list": {"scene": "demo", "id": [1]},
    "pose of three rows": {"objects": [{"mesh": "a.ply", "pose": [[1, 0, 0, 0]] * 3}]},
    "intrinsics missing cy": {
        "scene": "demo",
        "camera": {"intrinsics": {"fx": 1, "fy": 1, "cx": 0}},
    },
    "cameras a number": {"scene": "demo", "cameras": 4},
}

# what only the parser refuses: checks across keys and a dataclass's own, which the
# schema does not state (glshade.batch.schema.json_schema says so); listed so that the
# gap is known and a schema that learns one fails here until the row moves to BAD
PARSER_ONLY = {
    "two sources": {"scene": "demo", "mesh": "a.ply"},
    "no source": {"size": [8, 8]},
    "camera and cameras": {"scene": "demo", "camera": {"C": [0, 0, 5]}, "cameras": []},
    "size zero": {"scene": "demo", "size": [0, 8]},
    "png level 12": {"scene": "demo", "png_level": 12},
    "spot without its cone": {"scene": "demo", "lights": [{"type": "spot", "position": [0, 0, 1]}]},
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_job_is_refused_by_the_parser_and_the_schema(job_validator, case):
    job = BAD[case]
    with pytest.raises(ValueError):
        parse_job(dict(job), 0)
    assert not job_validator.is_valid(job), case


@pytest.mark.parametrize("case", sorted(PARSER_ONLY))
def test_what_only_the_parser_refuses(job_validator, case):
    job = PARSER_ONLY[case]
    with pytest.raises(ValueError):
        parse_job(dict(job), 0)
    assert job_validator.is_valid(job), case


def documented_jobs() -> list[tuple[str, dict]]:
    """Every job in the docs and the README: a ```json block that is one object holding a
    source key, and each [[job]] of a ```toml block."""
    jobs = []
    for page in sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")]):
        text = page.read_text()
        for lang, block in re.findall(r"^```(json|jsonl|toml)\n(.*?)^```", text, re.M | re.S):
            if lang == "toml":
                found = tomllib.loads(block).get("job", [])
            else:
                try:
                    found = [json.loads(block)]
                except ValueError:  # placeholders ("[[fx, 0, cx], ...]"): not a manifest
                    found = [json.loads(line) for line in block.splitlines() if _json(line)]
            for job in found:
                if isinstance(job, dict) and any(k in job for k in SOURCES):
                    jobs.append((f"{page.relative_to(ROOT)}: {job.get('id', '?')}", job))
    return jobs


def _json(line: str) -> bool:
    try:
        json.loads(line)
    except ValueError:
        return False
    return True


def test_every_documented_job_meets_the_schema_and_the_parser(job_validator, tmp_path):
    jobs = documented_jobs()
    assert len(jobs) >= 2, "docs/batch.md's examples are jobs"
    for where, job in jobs:
        errors = [e.message for e in job_validator.iter_errors(job)]
        assert not errors, (where, errors)
        # the parser reads it, beside the folders it names (randomize's backgrounds): the
        # examples' files are the reader's, so the parser is given a folder that has them
        folder = (job.get("randomize") or {}).get("backgrounds")
        if folder:
            (tmp_path / folder).mkdir(parents=True, exist_ok=True)
            write_png(tmp_path / folder / "one.png", np.zeros((2, 2, 3), dtype=np.uint8))
        parse_job(dict(job), 0, base=tmp_path)


def test_a_toml_manifest_meets_the_toml_schema(tmp_path):
    validator = jsonschema.Draft202012Validator(manifest_schema("toml"))
    path = tmp_path / "jobs.toml"
    path.write_text('[[job]]\nscene = "demo"\nsize = [8, 8]\n\n[[job]]\nmat = "hw3.mat"\n')
    document = tomllib.loads(path.read_text())
    assert validator.is_valid(document) and len(read_manifest(path)) == 2
    path.write_text('[[jobs]]\nscene = "demo"\n')  # the parser: "jobs: unknown key"
    with pytest.raises(ValueError, match="jobs: unknown key"):
        read_manifest(path)
    assert not validator.is_valid(tomllib.loads(path.read_text()))
    with pytest.raises(ValueError, match="^form: choose from jsonl, toml"):
        manifest_schema("yaml")

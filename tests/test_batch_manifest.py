"""The strict manifest schema: unknown keys by path with the nearest name, types by path,
booleans refused for numbers, relative paths, lazy views, duplicate outputs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from glshade.batch import expand, iter_frames, parse_job, read_manifest, run_batch
from glshade.batch.manifest import JobSpec, check_outputs
from glshade.scene import RenderOptions


def job(**keys):
    return {"scene": "demo", **keys}


@pytest.mark.parametrize(
    "raw, message",
    [
        (
            job(cameras={"orbit": {"views": 3, "upp": [0, 0, 1]}}),
            r"^cameras\.orbit\.upp: unknown key; did you mean 'up'\?",
        ),
        (job(material={"color": [1, 0, 0]}), r"^material\.color: unknown key; valid keys: ka"),
        (
            job(camera={"C": [0, -5, 1], "K": [0, 0, 0], "up": [0, 0, 1]}),
            r"^camera\.up: unknown key; did you mean 'u'\?",
        ),
        (job(shadng="phong"), r"^shadng: unknown key; did you mean 'shading'\?"),
        (
            job(cameras={"orbit": {"views": 2, "elevation": "high"}}),
            r"^cameras\.orbit\.elevation: expected a number",
        ),
        (job(formats=5), r"^formats: expected a list or one of png"),
        (job(material="red"), r"^material: expected an object"),
        (
            job(cameras={"orbit": {"views": True}}),
            r"^cameras\.orbit\.views: expected an integer, got a boolean",
        ),
        (job(png_level=True), r"^png_level: expected an integer, got a boolean"),
        (job(cameras={"orbit": {"views": 0}}), r"^cameras\.orbit\.views: a positive integer"),
        (job(lights=[{"position": [1, 2]}]), r"^lights\[0\]\.position: expected 3 numbers"),
        (
            job(lights=[{"position": [1, 2, True]}]),
            r"^lights\[0\]\.position\[2\]: expected a number",
        ),
        (job(cameras=[{"C": [0, 1, 2]}]), r"^cameras\[0\]\.K: missing"),
        (job(ambient=[0.1, float("nan"), 0.1]), r"^ambient\[1\]: expected a finite number"),
        (job(formats=["png", "tiff"]), r"^formats\[1\]: choose from png"),
        (job(size=[0, 10]), r"^size: expected \[rows, cols\] of positive"),
        ({"mesh": "a.obj", "scene": "demo"}, r"mesh, mat, scene, objects: give exactly one"),
        (job(shading="toon"), r"shading"),
        # degenerate frames, which rendered and were recorded done
        (job(cameras={"orbit": {"views": 2, "radius": 0}}), r"^cameras\.orbit\.radius: a dist"),
        (job(cameras={"orbit": {"views": 2, "radius": -3}}), r"^cameras\.orbit\.radius: a dis"),
        (job(cameras={"orbit": {"views": 2, "fov": 180}}), r"^cameras\.orbit\.fov: degrees, mo"),
        (job(cameras={"orbit": {"views": 2, "fov": 0}}), r"^cameras\.orbit\.fov: degrees, more"),
    ],
)
def test_bad_jobs_name_their_path(raw, message):
    with pytest.raises(ValueError, match=message):
        parse_job(raw, 0)


def test_the_schema_holds_every_render_option():
    from glshade.batch.manifest import NOT_OPTIONS

    names = {f.name for f in dataclasses.fields(JobSpec)}
    assert set(RenderOptions.__dataclass_fields__) - set(NOT_OPTIONS) <= names
    with pytest.raises(ValueError, match="^outputs: unknown key"):
        parse_job(job(outputs=["object_id"]), 0)


def test_relative_paths_resolve_against_the_manifest(tmp_path):
    j = parse_job({"mesh": "meshes/a.obj", "output": "out/{view}"}, 0, base=tmp_path)
    assert j.source["mesh"] == str(tmp_path / "meshes" / "a.obj")
    assert j.base(3) == str(tmp_path / "out" / "3")
    assert parse_job({"mesh": "/abs/a.obj"}, 0, base=tmp_path).source["mesh"] == "/abs/a.obj"


def test_views_are_lazy_and_shards_are_computed():
    j = parse_job(job(cameras={"orbit": {"views": 1e9}}, output="o/{view}"), 0)
    assert len(j.views) == 10**9 and j.views[123_456_789]["orbit"] == 123_456_789
    frames = list(iter_frames([j], (5, 10**7)))
    assert frames == [(0, v) for v in range(500, 600)]
    small = [
        parse_job(job(id=f"j{k}", cameras={"orbit": {"views": 5 + k}}, output="o/{id}/{view}"), k)
        for k in range(3)
    ]
    parts = [expand(small, (i, 4)) for i in range(4)]
    assert sum(parts, []) == expand(small)


def test_two_frames_writing_one_path_are_an_error(tmp_path):
    a = parse_job(job(id="a", output=str(tmp_path / "x")), 0)
    b = parse_job(job(id="b", output=str(tmp_path / "x")), 1)
    with pytest.raises(ValueError, match="would both write"):
        check_outputs([a, b])
    c = parse_job(job(id="c", output=str(tmp_path / "x.16"), formats=["png"]), 2)
    d = parse_job(job(id="d", output=str(tmp_path / "x"), formats=["png16"]), 3)
    with pytest.raises(ValueError, match="x.16.png"):
        check_outputs([c, d])
    big = [
        parse_job(
            job(id=k, cameras={"orbit": {"views": 10**6}}, output=str(tmp_path / "{view}")), 0
        )
        for k in "ef"
    ]
    with pytest.raises(ValueError, match="would both write"):
        check_outputs(big)  # two million paths, hashed
    manifest = tmp_path / "j.jsonl"
    manifest.write_text(
        json.dumps(job(id="a", output=str(tmp_path / "x")))
        + "\n"
        + json.dumps(job(id="b", output=str(tmp_path / "x")))
        + "\n"
    )
    with pytest.raises(ValueError, match="would both write"):
        run_batch(manifest, workers=1, progress=False)
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "j.jsonl.results.jsonl").exists()


def test_paths_past_the_old_limit_are_compared_exactly(tmp_path):
    # above 200,000 output paths only the patterns were compared: out/{view} and
    # out/1{view} both write out/12.png, and the check said nothing
    def jobs(second: str) -> list:
        return [
            parse_job(job(id=k, cameras={"orbit": {"views": 150_000}}, output=out), i)
            for i, (k, out) in enumerate([("a", "out/{view}"), ("b", second)])
        ]

    first = r"job 'a' view 10 and job 'b' view 0 would both write out/10.png"  # the first of many
    with pytest.raises(ValueError, match=first):
        check_outputs(jobs("out/1{view}"))
    with pytest.raises(
        ValueError, match="job .a. view 0 and job .b. view 0 would both write out/0.png"
    ):
        check_outputs(jobs("out/./{view}"))  # the same paths once normalised
    check_outputs(jobs("out/x{view}"))  # 300,000 distinct paths: no error


def test_toml_top_level_keys_are_checked(tmp_path):
    (tmp_path / "j.toml").write_text('[[jobs]]\nscene = "demo"\n')
    with pytest.raises(ValueError, match="jobs: unknown key; did you mean 'job'"):
        read_manifest(tmp_path / "j.toml")


# -- outputs are confined as inputs are ------------------------------------------------------


def escaping_jobs(root: Path, elsewhere: Path) -> list[dict]:
    """Jobs whose outputs leave the manifest's folder each way; and one that stays."""
    (root / "linkdir").symlink_to(elsewhere, target_is_directory=True)
    scene = {"scene": "demo", "size": [8, 8]}
    return [
        {"id": "good", **scene, "output": "out/{id}"},
        {"id": "absolute", **scene, "output": str(elsewhere / "abs_{view}")},  # "/etc/..."
        {"id": "dotdot", **scene, "output": f"../{elsewhere.name}/dd_{{view}}"},
        {"id": f"../../../{elsewhere.name}/byid", **scene},  # the default out/batch/{id}/...
        {"id": "link", **scene, "output": "linkdir/{id}"},
        {"id": "pad", **scene, "output": f"..{{view:/>2}}/../{elsewhere.name}/pad"},  # "../0/"
    ]


def test_outputs_outside_the_manifests_folder_are_refused_before_rendering(tmp_path, capsys):
    from glshade.cli import main

    root, elsewhere = tmp_path / "root", tmp_path / "elsewhere"
    root.mkdir()
    elsewhere.mkdir()
    manifest = root / "jobs.jsonl"
    manifest.write_text("\n".join(json.dumps(j) for j in escaping_jobs(root, elsewhere)) + "\n")
    assert main(["batch", str(manifest), "--workers", "1", "--no-progress"]) == 1
    assert list(elsewhere.iterdir()) == [], "a job wrote outside the manifest's folder"
    records = [json.loads(x) for x in (root / "jobs.jsonl.results.jsonl").read_text().splitlines()]
    failed = {r["id"]: r["error"] for r in records if r.get("status") == "failed"}
    done = {r["id"] for r in records if r.get("status") == "done"}
    assert done == {"good"} and (root / "out" / "good.png").is_file()
    assert set(failed) == {"absolute", "dotdot", "../../../elsewhere/byid", "link", "pad"}
    for job_id, error in failed.items():
        assert error.startswith(f"output: job {job_id!r} would write "), error
        assert "outside the manifest's folder" in error and "--output-root" in error, error
    assert f"resolves to {elsewhere.resolve()}/link" in failed["link"]  # symlinks resolved
    capsys.readouterr()
    # --output-root (or --allow-path) widens where jobs may write, as --allow-path does reads
    for wider in (["--output-root", str(tmp_path)], ["--allow-path", str(elsewhere)]):
        assert main(["batch", str(manifest), "--dry-run", *wider]) == 0
        assert "output: job" not in capsys.readouterr().out


def test_a_deeply_nested_manifest_names_its_file_and_line(tmp_path, capsys):
    # json's RecursionError is a RuntimeError: the batch stopped, exit 1, naming no file
    from glshade.cli import main

    deep = "[" * 100_000 + "]" * 100_000
    manifest = tmp_path / "deep.jsonl"
    manifest.write_text(json.dumps(job(id="ok")) + "\n" + '{"id": ' + deep + "}\n")
    assert main(["batch", str(manifest), "--dry-run"]) == 1  # one job not valid, as a bad line
    said = capsys.readouterr().out
    assert "deep.jsonl line 2: JSON nested too deeply to read" in said, said
    assert "1 frames in shard" in said  # the other job stands
    toml = tmp_path / "deep.toml"
    toml.write_text("[[job]]\nid = " + deep + "\n")
    assert main(["batch", str(toml), "--dry-run"]) == 2  # the whole file unreadable: bad input
    assert "deep.toml: TOML nested too deeply to read" in capsys.readouterr().err


def test_a_manifest_that_cannot_be_looked_at_is_bad_input(tmp_path, capsys):
    from glshade.cli import main

    long = tmp_path / ("a" * 300 + ".jsonl")
    assert main(["batch", str(long), "--dry-run"]) == 2  # was OSError: File name too long
    assert "JOBS: " in (err := capsys.readouterr().err) and "File name too long" in err
    assert main(["batch", str(tmp_path), "--dry-run"]) == 2
    assert "is a directory, not a regular file" in capsys.readouterr().err


def test_a_manifest_line_that_is_not_utf8_fails_alone_and_toml_names_its_file(tmp_path):
    """Found by scripts/fuzz_inputs.py: a bad byte gave a bare UnicodeDecodeError."""
    good = json.dumps({"id": "a", "scene": "demo", "size": [16, 16]}).encode()
    path = tmp_path / "jobs.jsonl"
    path.write_bytes(good + b"\n" + b'{"id": "b\xff"}\n' + good.replace(b'"a"', b'"c"') + b"\n")
    jobs = read_manifest(path)
    assert [j["id"] for j in jobs] == ["a", "line2", "c"]
    assert jobs[1]["_error"] == "line 2: not UTF-8 text"
    toml = tmp_path / "jobs.toml"
    toml.write_bytes(b'[[job]]\nid = "\xff"\n')
    with pytest.raises(
        ValueError, match=r"^JOBS: jobs.toml is not UTF-8 text \(invalid start byte at byte 14\)"
    ):
        read_manifest(toml)


def test_an_integer_too_large_for_a_float_is_named_not_an_overflow(tmp_path):
    """Found by scripts/fuzz_inputs.py: 10**400 gave OverflowError from math.isfinite."""
    path = tmp_path / "jobs.jsonl"
    path.write_text(
        '{"id": "a", "scene": "demo", "size": [16, 16], "ambient": [1' + "0" * 400 + ", 0, 0]}\n"
    )
    with pytest.raises(
        ValueError, match=r"^ambient\[0\]: expected a finite number, got an integer of 1329 bits"
    ):
        parse_job(read_manifest(path)[0], 0)


def test_a_schema_class_s_annotations_are_evaluated_once_not_per_job(monkeypatch):
    """Found by scripts/fuzz_inputs.py: typing.get_type_hints per job was 94% of a
    20,000-job manifest's parse (60 s, now 1.3 s under the same load)."""
    import typing

    from glshade.batch import schema

    calls = []
    real = typing.get_type_hints
    monkeypatch.setattr(typing, "get_type_hints", lambda cls: calls.append(cls) or real(cls))
    schema._type_hints.cache_clear()
    for k in range(50):
        parse_job({"id": f"j{k}", "scene": "demo", "size": [16, 16]}, k)
    assert calls and len(calls) == len(set(calls))  # each class once, not once a job
    schema._type_hints.cache_clear()

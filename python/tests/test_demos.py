"""verify, annotate and segment against the CLI on the same files."""

import json

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import bladec
from conftest import CALVIN, ROOT

DEMOS = CALVIN / "demos"


@pytest.fixture(scope="module")
def mutated(tmp_path_factory):
    """CALVIN with a flipped precondition: lifting needs the block lifted."""
    text = (CALVIN / "domain.bpddl").read_text()
    flipped = text.replace("(not (lifted ?block))", "(lifted ?block)", 1)
    assert flipped != text
    path = tmp_path_factory.mktemp("mutated") / "domain.bpddl"
    path.write_text(flipped)
    return path


@pytest.mark.parametrize("which", ["shipped", "mutated"])
def test_verify_is_the_cli_json(which, mutated, cli):
    path = CALVIN / "domain.bpddl" if which == "shipped" else mutated
    report = bladec.verify(bladec.Domain.load(path), [DEMOS])
    expected = json.loads(cli("verify", "--format", "json", path, DEMOS).stdout)
    assert report == expected
    if which == "mutated":
        lift = next(b for b in report["behaviors"] if b["name"] == "lift-block-table")
        assert lift["erroneous"] == lift["occurrences"] > 0 and lift["regenerate"]
        assert report["findings"][0]["literal"].startswith("(lifted")


def test_verify_threshold_and_merge(mutated):
    d = bladec.Domain.load(mutated)
    files = sorted(DEMOS.glob("*.json"))
    whole = bladec.verify(d, files, threshold=0.5)
    parts = [bladec.verify(d, files[:7], threshold=0.5), bladec.verify(d, files[7:], threshold=0.5)]
    assert bladec.merge_verify_reports(parts) == whole
    texts = [f.read_text() for f in files]
    assert bladec.verify_texts(d, texts, threshold=0.5) == whole
    with pytest.raises(ValueError, match="threshold"):
        bladec.merge_verify_reports([parts[0], bladec.verify(d, files[7:], threshold=0.2)])
    with pytest.raises(ValueError, match="threshold must lie"):
        bladec.verify(d, files, threshold=2)


def test_malformed_demo_raises_located(calvin, tmp_path):
    good = (DEMOS / "task1-000.json").read_text()
    bad = json.loads(good)
    bad["segments"][0]["end"] = 10**9
    jsonl = tmp_path / "demos.jsonl"
    jsonl.write_text(json.dumps(json.loads(good)) + "\n" + json.dumps(bad) + "\n")
    with pytest.raises(bladec.DemoError) as e:
        bladec.verify(calvin, [jsonl])
    err = e.value
    assert (err.file, err.line) == (str(jsonl), 2) and err.code.startswith("E03")
    assert str(err).startswith(f"{jsonl}:2: error[{err.code}]")
    report = bladec.verify(calvin, jsonl, keep_going=True)
    assert report["demos"] == 1 and len(report["skipped"]) == 1 and report["skipped"][0]["line"] == 2
    with pytest.raises(bladec.DemoError):
        bladec.annotate(calvin, [jsonl])
    labels = bladec.annotate(calvin, [jsonl], keep_going=True, details=True)
    assert len(labels.skipped) == 1 and labels.table.num_rows > 0
    with pytest.raises(OSError, match="cannot read"):
        bladec.verify(calvin, [tmp_path / "missing.jsonl"])
    with pytest.raises(TypeError):
        bladec.verify_texts(calvin, good)


@pytest.mark.parametrize("flags", [[], ["--per-frame"], ["--first-last-only"]])
def test_annotate_rows_are_the_cli_rows(calvin, cli, tmp_path, flags):
    table = bladec.annotate(calvin, [DEMOS], per_frame="--per-frame" in flags, first_last_only="--first-last-only" in flags)
    assert isinstance(table, pa.Table) and table.column_names == ["demo", "atom", "value", "start", "end"]
    out = tmp_path / "labels.jsonl"
    cli("annotate", CALVIN / "domain.bpddl", DEMOS, "-o", out, *flags)
    expected = [json.loads(line) for line in out.read_text().splitlines()]
    assert table.to_pylist() == expected
    # The CLI's Parquet file holds the same rows.
    pq_out = tmp_path / "labels.parquet"
    cli("annotate", CALVIN / "domain.bpddl", DEMOS, "-o", pq_out, *flags)
    assert pq.read_table(pq_out).to_pylist() == expected


def test_annotate_texts_and_empty(calvin):
    texts = [f.read_text() for f in sorted(DEMOS.glob("*.json"))[:3]]
    t = bladec.annotate_texts(calvin, texts)
    assert t.num_rows > 0 and set(t.column("demo").to_pylist()) == {json.loads(x)["id"] for x in texts}
    empty = bladec.annotate_texts(calvin, [])
    assert empty.num_rows == 0 and empty.column_names == ["demo", "atom", "value", "start", "end"]


def test_segment_is_the_cli_segmentation(cli, tmp_path):
    demo = next(bladec.sim.demos(1, seed=3))
    stream = tmp_path / "s.proprio.csv"
    stream.write_text(demo["proprio_csv"])
    prims = bladec.segment(stream)
    assert prims and {"name", "args", "start", "end"} <= set(prims[0])
    assert prims == bladec.segment(text=demo["proprio_csv"])
    out = tmp_path / "seg.json"
    cli("segment", stream, "-o", out)
    assert prims == json.loads(out.read_text())["primitives"]
    # The simulator's exact readings segment back into the true primitives.
    assert [(p["name"], p["start"], p["end"]) for p in prims] == [(p["name"], p["start"], p["end"]) for p in demo["trace"]["primitives"]]
    with pytest.raises(bladec.DemoError):
        bladec.segment(text="t,gripper_width\nx,y\n")
    with pytest.raises(TypeError):
        bladec.segment()

"""The Ray path on a local cluster of several worker processes: verification
equal to one `bladec verify` over the same demos, labels as partitioned
Parquet equal to `bladec annotate`'s rows."""

import json

import pyarrow.dataset as pds
import pytest

import bladec
import bladec.ray
from conftest import CALVIN

import ray


@pytest.fixture(scope="module")
def cluster():
    # A real local cluster (raylet, object store, worker processes), not
    # local mode: two map workers and a CPU for the read tasks (logical
    # CPUs; the machine has two cores).
    ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """The shipped demos, a JSONL file with one malformed line, and CALVIN
    with a flipped precondition (so there are findings to merge)."""
    root = tmp_path_factory.mktemp("corpus")
    files = sorted((CALVIN / "demos").glob("*.json"))
    bad = json.loads(files[0].read_text())
    bad["segments"][0]["behavior"] = "no-such-behavior"
    extra = root / "extra.jsonl"
    extra.write_text("\n".join(json.dumps(json.loads(f.read_text())) for f in files[:3]) + "\n" + json.dumps(bad) + "\n")
    domain = root / "domain.bpddl"
    domain.write_text((CALVIN / "domain.bpddl").read_text().replace("(not (lifted ?block))", "(lifted ?block)", 1))
    return domain, [CALVIN / "demos", extra]


@pytest.mark.parametrize("fmt", ["parquet", "jsonl"])
def test_ray_verify_equals_the_cli(cluster, corpus, cli, tmp_path, fmt):
    domain, demos = corpus
    shards = bladec.ray.shard(demos, tmp_path / "shards", 3, format=fmt)
    assert len(shards) == 3
    report = bladec.ray.verify(domain, shards, keep_going=True, batch_size=5, concurrency=2)
    expected = json.loads(cli("verify", "--format", "json", "--keep-going", domain, *demos).stdout)
    # Error rates and counts exactly as one machine's.
    assert report["behaviors"] == expected["behaviors"]
    assert report["demos"] == expected["demos"] and report["objects"] == expected["objects"]
    assert report["findings"] == expected["findings"]
    if fmt == "parquet":
        # The Parquet shards keep each demo's file and line: the whole document is the CLI's.
        assert report == expected
    else:
        assert [s["code"] for s in report["skipped"]] == [s["code"] for s in expected["skipped"]]


def test_ray_annotate_writes_partitioned_parquet(cluster, corpus, cli, tmp_path):
    domain, demos = corpus
    shards = bladec.ray.shard(demos, tmp_path / "shards", 3)
    out = tmp_path / "labels"
    rows = bladec.ray.annotate(domain, shards, out, keep_going=True, batch_size=4, concurrency=2)
    assert sorted(p.name for p in out.iterdir()) == [f"shard=shard-{k:05d}" for k in range(3)]
    table = pds.dataset(out, format="parquet", partitioning="hive").to_table()
    assert table.num_rows == rows
    got = sorted((r["demo"], r["atom"], r["value"], r["start"], r["end"]) for r in table.to_pylist())
    labels = tmp_path / "cli.jsonl"
    cli("annotate", "--keep-going", domain, *demos, "-o", labels)
    want = sorted(tuple(json.loads(line).values()) for line in labels.read_text().splitlines())
    assert got == want

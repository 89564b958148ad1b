"""Annotation and verification of demo corpora too big for one machine, on Ray.

The path, for a corpus sharded into files (``shard`` writes shards from
demo files and directories):

1. ``ray.data.read_parquet`` (shards with columns ``source``, ``line``,
   ``text``: each demo's JSON text exactly as it was, and where it came from)
   or ``ray.data.read_json`` (JSONL shards: Arrow infers a schema for the
   demos, and the texts are rebuilt from the rows with nulls left out).
2. ``map_batches`` with the bindings: every Ray worker loads the domain once
   and runs ``verify_texts`` / ``annotate_texts`` on its batches (which use
   every core of the worker's node through rayon).
3. Labels are written as Parquet partitioned by shard
   (``OUT/shard=NAME/*.parquet``); verification reports, one per batch, are
   summed by ``bladec.merge_verify_reports``, so the error rates are those of
   one ``bladec verify`` over every demo, exactly.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Union

import bladec

__all__ = ["shard", "read", "verify", "annotate"]

PathLike = Union[str, "os.PathLike[str]"]


def _demo_texts(paths: Sequence[PathLike]):
    """(source, line, text) of every demo in files and directories, in the
    order `bladec verify` reads them (directories sorted; a JSONL line each)."""
    for p in map(Path, paths):
        files = sorted(f for f in p.iterdir() if f.suffix in (".json", ".jsonl") and f.is_file()) if p.is_dir() else [p]
        for f in files:
            if f.suffix == ".jsonl":
                with open(f, encoding="utf-8") as lines:
                    for i, line in enumerate(lines, 1):
                        if line.strip():
                            yield str(f), i, line.rstrip("\r\n")
            else:
                yield str(f), None, f.read_text(encoding="utf-8")


def shard(demos: Sequence[PathLike], out: PathLike, shards: int, *, format: str = "parquet") -> List[Path]:
    """Splits demos into ``shards`` files of consecutive demos under ``out``.

    ``format="parquet"``: ``shard-00000.parquet``... with columns ``source``,
    ``line`` (null for a whole ``.json`` file) and ``text``, the demo's JSON as
    written. ``format="jsonl"``: ``shard-00000.jsonl``..., one demo per line
    (re-serialized compactly). Returns the shard paths, in order.
    """
    if shards < 1:
        raise ValueError(f"shards must be at least 1, not {shards}")
    rows = list(_demo_texts(demos))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    per = max(1, -(-len(rows) // shards))
    paths = []
    for k in range(shards):
        part = rows[k * per : (k + 1) * per]
        if format == "parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            path = out / f"shard-{k:05d}.parquet"
            table = pa.table(
                {"source": [r[0] for r in part], "line": pa.array([r[1] for r in part], pa.int64()), "text": [r[2] for r in part]}
            )
            pq.write_table(table, path)
        elif format == "jsonl":
            path = out / f"shard-{k:05d}.jsonl"
            with open(path, "w", encoding="utf-8") as f:
                for r in part:
                    f.write(json.dumps(json.loads(r[2]), separators=(",", ":")) + "\n")
        else:
            raise ValueError(f"unknown shard format {format!r}: expected 'parquet' or 'jsonl'")
        paths.append(path)
    return paths


def _strip_nulls(v: Any) -> Any:
    # Arrow gives every row every field of the inferred schema; a field a
    # demo did not have comes back as null and is left out again.
    if isinstance(v, dict):
        return {k: _strip_nulls(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_strip_nulls(x) for x in v]
    return v


def _texts(batch: Any) -> List[str]:
    """Demo texts of a pyarrow batch from either reader."""
    names = batch.column_names
    if "text" in names and "segments" not in names:
        return batch.column("text").to_pylist()
    rows = batch.drop_columns([c for c in ("path", "shard") if c in names]).to_pylist()
    return [json.dumps(_strip_nulls(r), separators=(",", ":")) for r in rows]


def read(shards: Sequence[PathLike]) -> Any:
    """A ``ray.data.Dataset`` over Parquet or JSONL shards (by extension),
    with a ``shard`` column naming each row's shard file."""
    import ray.data

    paths = [os.fspath(p) for p in shards]
    if paths and all(p.endswith(".parquet") for p in paths):
        ds = ray.data.read_parquet(paths, include_paths=True)
    elif paths and all(p.endswith(".jsonl") for p in paths):
        ds = ray.data.read_json(paths, include_paths=True)
    else:
        raise ValueError("give shards that are all .parquet or all .jsonl files")

    def name(batch: Any) -> Any:
        import pyarrow as pa
        import pyarrow.compute as pc

        stems = [Path(p).stem for p in batch.column("path").to_pylist()]
        return batch.append_column("shard", pa.array(stems, pa.string()))

    return ds.map_batches(name, batch_format="pyarrow")


def _workers() -> int:
    """Map workers for the cluster: one per CPU, less one left to the read
    tasks (Ray Data's readers need a CPU of their own; actors holding every
    CPU would leave them none)."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)) - 1)


def _ordered() -> None:
    import ray.data

    # Batches come back in input order, so findings keep the CLI's order.
    ray.data.DataContext.get_current().execution_options.preserve_order = True


def _located(batch: Any) -> Dict[str, Any]:
    """Where each demo of a batch came from: Parquet shards keep the
    original file and line (so skipped demos are located as the CLI
    locates them); JSONL shards name the shard file."""
    names = batch.column_names
    if "source" in names and "line" in names:
        return dict(source=batch.column("source").to_pylist(), lines=batch.column("line").to_pylist())
    return dict(source=batch.column("shard").to_pylist() if "shard" in names else "<batch>", lines=None)


class _Verifier:
    def __init__(self, domain: str, problem: Optional[str], threshold: float, keep_going: bool, primitives: bool):
        self.domain = bladec.Domain.load(domain)
        self.problem = bladec.Problem.load(problem, self.domain) if problem else None
        self.options = dict(threshold=threshold, keep_going=keep_going, primitives=primitives)

    def __call__(self, batch: Any) -> Dict[str, Any]:
        report = bladec.verify_texts(self.domain, _texts(batch), problem=self.problem, **_located(batch), **self.options)
        return {"report": [json.dumps(report)]}


def verify(
    domain: PathLike,
    shards: Sequence[PathLike],
    *,
    problem: Optional[PathLike] = None,
    threshold: float = 0.2,
    keep_going: bool = False,
    primitives: bool = True,
    batch_size: int = 4096,
    concurrency: Optional[int] = None,
) -> Dict[str, Any]:
    """Algorithm 1 over sharded demos on the Ray cluster: the dict of
    ``bladec verify --format json`` over all of them (``ray.init`` first)."""
    _ordered()
    ds = read(shards)
    if concurrency is None:
        concurrency = _workers()
    reports = ds.map_batches(
        _Verifier,
        fn_constructor_kwargs=dict(domain=os.fspath(domain), problem=os.fspath(problem) if problem else None, threshold=threshold, keep_going=keep_going, primitives=primitives),
        batch_size=batch_size,
        batch_format="pyarrow",
        concurrency=concurrency,
    )
    parts = [json.loads(r["report"]) for r in reports.take_all()]
    if not parts:
        parts = [bladec.verify_texts(bladec.Domain.load(domain), [], threshold=threshold)]
    return bladec.merge_verify_reports(parts)


class _Annotator:
    def __init__(self, domain: str, problem: Optional[str], per_frame: bool, first_last_only: bool, keep_going: bool):
        self.domain = bladec.Domain.load(domain)
        self.problem = bladec.Problem.load(problem, self.domain) if problem else None
        self.options = dict(per_frame=per_frame, first_last_only=first_last_only, keep_going=keep_going)

    def __call__(self, batch: Any) -> Any:
        import pyarrow as pa

        table = bladec.annotate_texts(self.domain, _texts(batch), problem=self.problem, **_located(batch), **self.options)
        # Plain strings: blocks from different workers have different dictionaries.
        table = table.cast(pa.schema([("demo", pa.string()), ("atom", pa.string()), ("value", pa.bool_()), ("start", pa.int64()), ("end", pa.int64())]))
        shard = batch.column("shard")[0].as_py() if batch.num_rows else "empty"
        return table.append_column("shard", pa.array([shard] * table.num_rows, pa.string()))


def annotate(
    domain: PathLike,
    shards: Sequence[PathLike],
    out: PathLike,
    *,
    problem: Optional[PathLike] = None,
    per_frame: bool = False,
    first_last_only: bool = False,
    keep_going: bool = False,
    batch_size: int = 4096,
    concurrency: Optional[int] = None,
) -> int:
    """Algorithm 2 over sharded demos on the Ray cluster; labels (demo,
    atom, value, start, end) written as Parquet under ``out``, partitioned
    by shard (``out/shard=NAME/``). Returns the number of label rows."""
    _ordered()
    ds = read(shards)
    if concurrency is None:
        concurrency = _workers()
    labels = ds.map_batches(
        _Annotator,
        fn_constructor_kwargs=dict(domain=os.fspath(domain), problem=os.fspath(problem) if problem else None, per_frame=per_frame, first_last_only=first_last_only, keep_going=keep_going),
        batch_size=batch_size,
        batch_format="pyarrow",
        concurrency=concurrency,
    ).materialize()
    labels.write_parquet(os.fspath(out), partition_cols=["shard"])
    return labels.count()

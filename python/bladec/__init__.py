"""bladec from Python: BLADE behavior libraries (BPDDL) as Python objects.

Mirrors the Rust library rather than the CLI:

- ``Domain.load(path)`` / ``Domain.parse(text)`` and ``Problem.load(path, domain)``
  give the typed IR (``types``, ``predicates``, ``behaviors``, ``constants``,
  ``objects``) as Python objects; a load with errors raises ``CheckError``,
  whose ``.diagnostics`` are ``Diagnostic`` objects (code, severity, message,
  file, line, column, help, labels).
- ``plan(domain, problem, search="lama", time_limit=10)`` returns the plan as a
  list of step texts; ``validate(domain, problem, steps).valid`` checks any plan.
- ``verify(domain, demos)`` is Algorithm 1: the dict of
  ``bladec verify --format json``; ``annotate(domain, demos)`` is Algorithm 2:
  a ``pyarrow.Table`` (demo, atom, value, start, end); ``segment(stream)``
  cuts a proprioception stream into contact primitives.
- ``Executor(domain, problem, perception=..., policies=..., environment=...,
  geometry=..., observer=...)`` runs the bi-level executor with parts written
  in Python: ``run()`` a whole episode, or ``start()`` an ``Episode`` that a
  robot loop steps with ``step(observation)`` -> ``Decision`` (act, observe,
  stop) and ends with ``finish()``; ``symbolic_environment()`` is the
  built-in symbolic world to step against.
- ``bladec.sim`` runs simulator episodes and generates demos; ``bladec.ray``
  annotates and verifies sharded corpora on a Ray cluster; ``bladec.torch``
  turns labels and the demos' point clouds into PyTorch datasets and binds
  TorchScript saved from PyTorch in an ``artifacts.toml`` the runtime loads.

Heavy calls release the GIL; every error is a Python exception.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

from ._native import (
    Behavior,
    CheckError,
    DemoError,
    Decision,
    Diagnostic,
    Domain,
    Episode,
    Executor,
    ExecutorError,
    Label,
    Object,
    Observation,
    Parameter,
    PlanError,
    Predicate,
    Problem,
    RunReport,
    SymbolicEnvironment,
    Tensor,
    Type,
    Validation,
    merge_verify_reports,
    plan,
    segment,
    validate,
    verify,
    verify_texts,
)
from . import _native
from . import sim

__all__ = [
    "Behavior",
    "CheckError",
    "DemoError",
    "Decision",
    "Diagnostic",
    "Domain",
    "Episode",
    "Executor",
    "ExecutorError",
    "Label",
    "Object",
    "Observation",
    "Parameter",
    "PlanError",
    "Predicate",
    "Problem",
    "RunReport",
    "SymbolicEnvironment",
    "Tensor",
    "Type",
    "Validation",
    "annotate",
    "annotate_texts",
    "merge_verify_reports",
    "plan",
    "segment",
    "validate",
    "verify",
    "verify_texts",
]

PathLike = Union[str, "os.PathLike[str]"]


def _table(columns: Dict[str, Any]) -> "Any":
    """Wraps the label columns built in Rust as a ``pyarrow.Table``.

    The buffers are Python ``bytes`` filled by Rust in Arrow's layout; pyarrow
    uses them as they are (``pa.py_buffer`` does not copy). ``demo`` and
    ``atom`` are dictionary-encoded: each name is stored once.
    """
    import pyarrow as pa

    n = columns["rows"]

    def names(parts: Any) -> "pa.Array":
        offsets, data, count = parts
        return pa.Array.from_buffers(pa.string(), count, [None, pa.py_buffer(offsets), pa.py_buffer(data)])

    def dictionary(key: str) -> "pa.Array":
        indices = pa.Array.from_buffers(pa.int32(), n, [None, pa.py_buffer(columns[key])])
        return pa.DictionaryArray.from_arrays(indices, names(columns[key + "_names"]))

    table = pa.Table.from_arrays(
        [
            dictionary("demo"),
            dictionary("atom"),
            pa.Array.from_buffers(pa.bool_(), n, [None, pa.py_buffer(columns["value"])]),
            pa.Array.from_buffers(pa.int64(), n, [None, pa.py_buffer(columns["start"])]),
            pa.Array.from_buffers(pa.int64(), n, [None, pa.py_buffer(columns["end"])]),
        ],
        names=["demo", "atom", "value", "start", "end"],
    )
    meta = {b"bladec.conflicts": str(len(columns["conflicts"])).encode(), b"bladec.skipped": str(len(columns["skipped"])).encode()}
    return table.replace_schema_metadata(meta)


class Labels:
    """What ``annotate(..., details=True)`` returns: the table, the
    conflicting labels that were left out, and the demos skipped."""

    def __init__(self, table: Any, conflicts: List[Dict[str, Any]], skipped: List[Dict[str, Any]]):
        self.table = table
        self.conflicts = conflicts
        self.skipped = skipped

    def __repr__(self) -> str:
        return f"Labels({self.table.num_rows} rows, {len(self.conflicts)} conflicts, {len(self.skipped)} skipped)"


def annotate(
    domain: Domain,
    demos: Union[PathLike, Sequence[PathLike]],
    *,
    problem: Optional[Problem] = None,
    per_frame: bool = False,
    first_last_only: bool = False,
    keep_going: bool = False,
    details: bool = False,
) -> Any:
    """Algorithm 2 (predicate annotation) over demo files and directories.

    Returns a ``pyarrow.Table`` with columns demo, atom, value, start, end:
    ``atom`` has ``value`` on frames ``start..=end`` of ``demo`` (the rows of
    ``bladec annotate``, in the same order). ``per_frame=True`` gives one row
    per frame; ``first_last_only=True`` is the paper's baseline (labels on
    each segment's first and last frame only). Conflicting labels are left
    out, as the CLI does; ``details=True`` returns a ``Labels`` with the
    table, the conflicts and the skipped demos. A malformed demo raises
    ``DemoError`` unless ``keep_going=True``.
    """
    cols = _native.annotate_columns(domain, demos, problem=problem, per_frame=per_frame, first_last_only=first_last_only, keep_going=keep_going)
    table = _table(cols)
    return Labels(table, cols["conflicts"], cols["skipped"]) if details else table


def annotate_texts(
    domain: Domain,
    texts: Sequence[str],
    *,
    problem: Optional[Problem] = None,
    per_frame: bool = False,
    first_last_only: bool = False,
    keep_going: bool = False,
    source: Union[str, Sequence[str]] = "<texts>",
    lines: Optional[Sequence[Optional[int]]] = None,
    details: bool = False,
) -> Any:
    """``annotate`` on demo JSON texts in memory, one demo each. ``source``
    (a str, or one per text) and ``lines`` (one per text; ``None`` for a whole
    ``.json`` file; default 1, 2, ...) locate them in errors."""
    cols = _native.annotate_texts_columns(
        domain, texts, problem=problem, per_frame=per_frame, first_last_only=first_last_only, keep_going=keep_going, source=source, lines=lines
    )
    table = _table(cols)
    return Labels(table, cols["conflicts"], cols["skipped"]) if details else table

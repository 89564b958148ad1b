"""Labels from ``annotate`` joined with the demos' per-frame observations,
as PyTorch datasets, and TorchScript classifiers bound by an
``artifacts.toml`` the runtime loads.

The point-cloud path (what ``bladec train classifiers`` trains on, and
what the runtime feeds a bound classifier; the input layout is docs/learn.md,
"Training", **Input**):

- ``cloud_datasets(domain, demos, labels)``: per predicate a
  ``CloudDataset`` of ``(input, target)`` rows, built in Rust by the
  learner's own code from each demo's ``ID.clouds.parquet``, so a model
  trained on it is a drop-in for the manifest: input ``[2k*32*7]`` floats
  (the k argument clouds now, then at the demo's first frame; 32 points of
  ``x, y, z, r, g, b, valid``), target 1.0 or 0.0;
- ``split_demos(ids, seed, held_out)``: ``bladec train``'s held-out split
  by demo;
- ``write_artifacts(path, domain, [Classifier(...)])``: the manifest
  binding the TorchScript files saved, checked as ``bladec check`` checks
  it before anything is written; ``check_artifacts`` is ``bladec check``;
- ``score(path, domain, demos, models)``: ``bladec score`` with the models
  run in this process (a ``torch.nn.Module`` per model file), so the
  TorchScript files can be checked against the modules they came from.

The feature path (``frame_samples``, ``LabelDataset``) needs no clouds: for
every labelled frame of an atom of ``predicate``, the input vector is the
gripper's features followed, for each argument object in order, by its pose
``[x, y, z, yaw]``, its joint position and its switch state (0 where the
object has none); the target is the label's value. The per-frame features
are those ``bladec sim demos`` writes (``ID.features.jsonl``, one object per
frame: ``t``, ``gripper``, ``pose/BODY``, ``joint/BODY``, ``switch/BODY``).

torch is imported only when a dataset or model is made.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

from . import _native
from ._native import ArtifactsError, Domain

__all__ = [
    "ArtifactsError",
    "Classifier",
    "CloudDataset",
    "LabelDataset",
    "check_artifacts",
    "cloud_datasets",
    "features_of",
    "frame_samples",
    "score",
    "split_demos",
    "write_artifacts",
]

GRIPPER = 6
PER_OBJECT = 6


def features_of(frame: Dict[str, Any], args: Sequence[str]) -> List[float]:
    """The input vector of an atom with arguments ``args`` at one frame."""
    x = list(frame.get("gripper", [0.0] * GRIPPER))[:GRIPPER]
    x += [0.0] * (GRIPPER - len(x))
    for a in args:
        pose = list(frame.get(f"pose/{a}", [0.0, 0.0, 0.0, 0.0]))[:4]
        x += pose + [0.0] * (4 - len(pose))
        x.append(float((frame.get(f"joint/{a}") or [0.0])[0]))
        x.append(float((frame.get(f"switch/{a}") or [0.0])[0]))
    return x


def _atom(text: str) -> Tuple[str, List[str]]:
    words = text.strip("()").split()
    return words[0], words[1:]


def frame_samples(
    labels: Any, features_dir: Union[str, "os.PathLike[str]"], predicate: str
) -> Tuple[List[List[float]], List[float], List[Tuple[str, str, int]]]:
    """Inputs, targets and (demo, atom, frame) of every labelled frame of
    ``predicate``'s atoms. ``labels`` is the table of ``bladec.annotate``
    (ranges or ``per_frame=True``); each demo's ``DEMO.features.jsonl`` is
    read from ``features_dir`` once. A demo without its features file is an
    error (its labels would silently vanish otherwise)."""
    rows = [r for r in labels.to_pylist() if _atom(r["atom"])[0] == predicate]
    by_demo: Dict[str, List[Dict[str, Any]]] = {}
    xs: List[List[float]] = []
    ys: List[float] = []
    where: List[Tuple[str, str, int]] = []
    for r in rows:
        demo = r["demo"]
        if demo not in by_demo:
            path = Path(features_dir) / f"{demo}.features.jsonl"
            if not path.is_file():
                raise FileNotFoundError(f"labels of demo {demo} have no per-frame features: {path} is missing")
            with open(path, encoding="utf-8") as f:
                by_demo[demo] = [json.loads(line) for line in f if line.strip()]
        frames = by_demo[demo]
        _, args = _atom(r["atom"])
        for t in range(r["start"], r["end"] + 1):
            if t >= len(frames):
                raise ValueError(f"demo {demo}: label of {r['atom']} on frame {t}, but the features end at frame {len(frames) - 1}")
            xs.append(features_of(frames[t], args))
            ys.append(1.0 if r["value"] else 0.0)
            where.append((demo, r["atom"], t))
    return xs, ys, where


class LabelDataset:
    """A ``torch.utils.data.Dataset`` of ``(input, target)`` float tensors
    for one predicate, ready for a ``DataLoader``."""

    def __init__(self, labels: Any, features_dir: Union[str, "os.PathLike[str]"], predicate: str):
        import torch

        xs, ys, self.where = frame_samples(labels, features_dir, predicate)
        width = GRIPPER + PER_OBJECT * (len(_atom(self.where[0][1])[1]) if self.where else 0)
        self.inputs = torch.tensor(xs, dtype=torch.float32).reshape(len(xs), width)
        self.targets = torch.tensor(ys, dtype=torch.float32)

    def __len__(self) -> int:
        return len(self.targets)

    def __getitem__(self, i: int) -> Any:
        return self.inputs[i], self.targets[i]


PathLike = Union[str, "os.PathLike[str]"]


def _label_columns(labels: Any) -> Any:
    """A label file's path as it is; a ``pyarrow.Table`` (``annotate``'s)
    or a dict of lists as the dict of columns the native side reads."""
    if isinstance(labels, (str, os.PathLike)):
        return os.fspath(labels)
    if isinstance(labels, dict):
        return labels
    if hasattr(labels, "column_names") and hasattr(labels, "column"):
        return {name: labels.column(name).to_pylist() for name in ("demo", "atom", "value", "start", "end") if name in labels.column_names}
    raise TypeError(f"labels must be annotate's pyarrow.Table, a dict of columns or a label file's path, not {type(labels).__name__}")


class CloudDataset:
    """A ``torch.utils.data.Dataset`` of one predicate's labelled frames:
    ``(input, target)`` with ``input`` ``[width]`` float32 (the layout of
    docs/learn.md, ``width = 2 * arity * 32 * 7``) and ``target`` a float32
    scalar (1.0 true). ``inputs`` ``[N, width]`` and ``targets`` ``[N]`` are
    the whole set; ``demo[i]`` and ``frame[i]`` say where row ``i`` is from;
    ``scope`` and ``distinct`` are what ``write_artifacts`` binds (the
    kinds of objects labelled at each argument)."""

    def __init__(self, predicate: str, examples: Dict[str, Any]):
        import torch

        self.predicate = predicate
        self.arity: int = examples["arity"]
        self.width: int = examples["width"]
        n = examples["count"]
        # bytearrays filled in Rust: viewed, not copied.
        self.inputs = torch.frombuffer(examples["inputs"], dtype=torch.float32, count=n * self.width).reshape(n, self.width) if n else torch.zeros(0, self.width)
        self.targets = torch.frombuffer(examples["targets"], dtype=torch.float32, count=n) if n else torch.zeros(0)
        self.demo: List[str] = examples["demo"]
        self.frame: List[int] = examples["frame"]
        self.positives: int = examples["positives"]
        self.negatives: int = examples["negatives"]
        self.scope: List[List[List[str]]] = examples["scope"]
        self.distinct: bool = examples["distinct"]

    def __len__(self) -> int:
        return len(self.frame)

    def __getitem__(self, i: int) -> Any:
        return self.inputs[i], self.targets[i]

    def __repr__(self) -> str:
        return f"CloudDataset({self.predicate!r}, {len(self)} frames: {self.positives} true, {self.negatives} false)"


def cloud_datasets(domain: Domain, demos: Union[PathLike, Sequence[PathLike]], labels: Any, *, demo_ids: Optional[Sequence[str]] = None) -> Dict[str, CloudDataset]:
    """Per fluent predicate with labels, its ``CloudDataset``: every
    perceived frame of the demos that a label row covers (a frame labelled
    both ways is left out), exactly the examples of ``bladec train
    classifiers``. ``demos``: folders or ``ID.json`` files with
    ``ID.clouds.parquet`` beside them (``bladec sim demos`` or
    ``bladec.sim.demos(out=...)``); ``labels``: ``bladec.annotate``'s table
    (or a label file of ``bladec annotate -o``); ``demo_ids``: only these
    demos (e.g. the training side of ``split_demos``)."""
    found = _native.classifier_examples(domain, demos, _label_columns(labels), list(demo_ids) if demo_ids is not None else None)
    return {p: CloudDataset(p, ex) for p, ex in found.items()}


def split_demos(ids: Sequence[str], seed: int = 0, held_out: float = 0.2) -> Tuple[List[str], List[str]]:
    """``(train, held_out)`` demo ids, the split of ``bladec train
    classifiers --seed SEED --held-out HELD_OUT``: a demo is held out when
    a seeded hash of its id falls below ``held_out`` (with two or more
    demos, each side gets one at least)."""
    return _native.split_demos(list(ids), seed, held_out)


class Classifier(NamedTuple):
    """One predicate's TorchScript file for ``write_artifacts``: ``model``
    relative to the manifest's folder; ``scope`` and ``distinct`` as a
    ``CloudDataset`` has them (``None``: any object at every argument)."""

    predicate: str
    model: str
    threshold: float = 0.5
    scope: Optional[List[List[List[str]]]] = None
    distinct: bool = False


def write_artifacts(path: PathLike, domain: Domain, classifiers: Sequence[Classifier], *, points: int = 32) -> Dict[str, List[str]]:
    """Writes the ``artifacts.toml`` at ``path`` binding each classifier
    (``source = "model"``, the cloud fields it reads, input ``[2k*points*7]``,
    output ``[1]``, threshold and scope) and ``domain.bpddl`` beside it (the
    domain the manifest names). The text is validated first by the checks of
    ``bladec check`` (the predicates exist, the model files exist, shapes add
    up); an invalid one raises ``ArtifactsError`` and writes nothing. Files
    are written atomically. Returns what ``check_artifacts`` returns."""
    rows = [(c.predicate, c.model, float(c.threshold), c.scope or [], bool(c.distinct)) for c in classifiers]
    return _native.write_artifacts(os.fspath(path), domain, rows, points)


def check_artifacts(path: PathLike, domain: Domain) -> Dict[str, List[str]]:
    """``bladec check ARTIFACTS --domain D``: the predicates bound to
    classifiers, sensors and geometry and the behaviors with policies, or
    ``ArtifactsError`` (``.file``, ``.line``, ``.column``, ``.help``)."""
    return _native.check_artifacts(os.fspath(path), domain)


def score(path: PathLike, domain: Domain, demos: Union[PathLike, Sequence[PathLike]], models: Mapping[str, Callable[[Any], Any]]) -> Dict[str, Any]:
    """``bladec score --artifacts PATH DEMOS --format json``, with each
    model file of the manifest run by ``models[file]`` (a module or callable
    taking ``[B, width]`` float32 and returning ``B`` probabilities; keys are
    the manifest's ``model`` values, or paths that resolve to the same file)
    instead of libtorch. The frames, atoms, scopes and ground truth are those
    of ``bladec score``: the two agree when the TorchScript files hold these
    models."""
    import torch

    base = Path(path).parent
    by_file = {os.path.realpath(base / k): m for k, m in models.items()}

    def load(file: str) -> Callable[[Any, Tuple[int, ...]], List[float]]:
        model = by_file.get(os.path.realpath(file))
        if model is None:
            raise KeyError(f"no model given for {file} (models has {sorted(models)})")

        def forward(buf: bytearray, shape: Tuple[int, ...]) -> List[float]:
            x = torch.frombuffer(buf, dtype=torch.float32).reshape(shape)
            with torch.no_grad():
                return model(x).reshape(-1).tolist()

        return forward

    return _native.score_artifacts(os.fspath(path), domain, demos, load)

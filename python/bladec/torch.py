"""Labels from ``annotate`` joined with the simulator's per-frame
observations, as training samples for a PyTorch classifier.

``frame_samples`` does the join without torch: for every labelled frame of
an atom of ``predicate``, the input vector is the gripper's features
followed, for each argument object in order, by its pose ``[x, y, z, yaw]``,
its joint position and its switch state (0 where the object has none); the
target is the label's value. The per-frame features are those ``bladec sim
demos`` writes (``ID.features.jsonl``, one object per frame: ``t``,
``gripper``, ``pose/BODY``, ``joint/BODY``, ``switch/BODY``).
``LabelDataset`` wraps the samples as a ``torch.utils.data.Dataset`` (torch
is imported only then).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

__all__ = ["frame_samples", "features_of", "LabelDataset"]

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

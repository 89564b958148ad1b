"""The rapier3d tabletop from Python: task episodes and play-like demos.

A scene is a name under ``domains/`` (``"calvin"``, ``"boil-water"``,
``"make-tea"``) or a path to a ``scene.toml``; its domain is the
``domain.bpddl`` beside it, its tasks ``problems/taskN.bpddl``, and a task
whose robot does not know the true initial state has it in
``truth/taskN.bpddl`` (as ``bladec run`` and ``bladec sim demos`` read them).
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Union

from . import _native
from ._native import Domain, Problem, RunReport

__all__ = ["Scene", "run", "demos", "write_demo"]


class Scene:
    """A scene file with its domain and tasks, loaded and checked."""

    def __init__(self, scene: Union[str, "os.PathLike[str]"] = "calvin", *, root: Union[str, "os.PathLike[str]"] = "domains"):
        text = os.fspath(scene)
        path = Path(text) if text.endswith(".toml") or "/" in text else Path(root) / text / "scene.toml"
        if not path.is_file():
            shipped = sorted(p.parent.name for p in Path(root).glob("*/scene.toml"))
            hint = f"; scenes under {root}/: {', '.join(shipped)}" if shipped else ""
            raise FileNotFoundError(f"no scene file {path}{hint}; or give a path to a scene.toml")
        self.path = path
        self.dir = path.parent
        self.domain = Domain.load(self.dir / "domain.bpddl")

    def tasks(self) -> List[int]:
        """The task numbers of ``problems/task*.bpddl``, sorted."""
        found = (re.fullmatch(r"task(\d+)\.bpddl", p.name) for p in (self.dir / "problems").glob("task*.bpddl"))
        return sorted(int(m.group(1)) for m in found if m)

    def problem(self, task: int) -> Problem:
        path = self.dir / "problems" / f"task{task}.bpddl"
        if not path.is_file():
            raise FileNotFoundError(f"task {task} of scene {self.path}: {path} does not exist")
        return Problem.load(path, self.domain)

    def starts(self) -> List[Problem]:
        """The true initial states demos start from, as ``bladec sim demos``
        takes them: for every task, its problem and its variations
        (``problems/taskN-*.bpddl``, sorted), each as ``truth/STEM.bpddl``
        where there is one, else as the problem itself."""
        out = []
        for n in self.tasks():
            stems = [f"task{n}"] + sorted(
                p.name[: -len(".bpddl")] for p in (self.dir / "problems").glob(f"task{n}-*.bpddl") if len(p.name) > len(f"task{n}-.bpddl")
            )
            for stem in stems:
                truth = self.dir / "truth" / f"{stem}.bpddl"
                out.append(Problem.load(truth if truth.is_file() else self.dir / "problems" / f"{stem}.bpddl", self.domain))
        return out

    def truth(self, task: int) -> Optional[Problem]:
        """The task's true initial state when it differs from the problem's."""
        path = self.dir / "truth" / f"task{task}.bpddl"
        return Problem.load(path, self.domain) if path.is_file() else None

    def __repr__(self) -> str:
        return f"Scene({str(self.path)!r}, tasks={self.tasks()})"


def run(
    scene: Union[str, "os.PathLike[str]", Scene] = "calvin",
    task: int = 1,
    *,
    seed: int = 0,
    state: int = 0,
    noise: float = 0.0,
    perturb: float = 0.0,
    perception: Any = None,
) -> RunReport:
    """Runs one episode of a task in the simulator through the executor.

    ``state`` picks the sampled initial state, ``seed`` the gripper's start
    and the perception noise (each fluent atom flipped with probability
    ``noise``), ``perturb`` the probability of the scene's perturbations.
    ``perception``, an object with ``perceive(observation)``, replaces the
    scene's ground truth (a learned classifier, say). The report's
    ``success`` says whether the goal holds in the true final state;
    ``trace`` is the execution trace.
    """
    s = scene if isinstance(scene, Scene) else Scene(scene)
    return _native.sim_episode(
        s.path, s.problem(task), truth=s.truth(task), task=f"task{task}", seed=seed, state=state, noise=noise, perturb=perturb, perception=perception
    )


def demos(
    n: int,
    *,
    seed: int = 0,
    scene: Union[str, "os.PathLike[str]", Scene] = "calvin",
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    min_behaviors: int = 3,
    max_behaviors: int = 6,
    boundary_noise: int = 6,
    perceive_every: int = 5,
) -> Iterator[Dict[str, Any]]:
    """Generates ``n`` play-like demos (those of ``bladec sim demos --n N --seed S``).

    Yields one dict per demo: ``id``, ``trace`` (the demo trace), and the
    texts of its files, ``trace_json``, ``proprio_csv`` and ``features_jsonl``,
    ``features`` (one dict per frame) and ``perceived`` (the bytes of
    ``frames.parquet``, ``clouds.parquet`` and ``truth.parquet``: the depth
    camera's clouds and the true atoms every ``perceive_every`` frames, where
    the scene has a camera). With ``out``, each is also written there as the
    CLI writes it (``ID.json``, ``ID.proprio.csv``, ``ID.features.jsonl``,
    ``ID.SUFFIX``).
    """
    s = scene if isinstance(scene, Scene) else Scene(scene)
    problems = s.starts()
    if not problems:
        raise ValueError(f"scene {s.path} has no problems/task*.bpddl to start demos from")
    for i in range(n):
        d = _native.sim_demo(
            s.path,
            problems,
            seed=seed,
            index=i,
            min_behaviors=min_behaviors,
            max_behaviors=max_behaviors,
            boundary_noise=boundary_noise,
            perceive_every=perceive_every,
        )
        if out is not None:
            write_demo(d, out)
        yield d


def _write_atomic(path: Path, data: Union[str, bytes]) -> None:
    """Writes through a temporary file and a rename: a reader never sees half a file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_demo(demo: Dict[str, Any], out: Union[str, "os.PathLike[str]"]) -> Path:
    """Writes a demo from ``demos`` into folder ``out``; returns its trace's path."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    stem = folder / demo["id"]
    _write_atomic(stem.with_suffix(".json"), demo["trace_json"])
    _write_atomic(stem.with_suffix(".proprio.csv"), demo["proprio_csv"])
    _write_atomic(stem.with_suffix(".features.jsonl"), demo["features_jsonl"])
    for suffix, data in demo.get("perceived", {}).items():
        _write_atomic(stem.with_suffix("." + suffix), data)
    return stem.with_suffix(".json")

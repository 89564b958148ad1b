"""Type stubs of the pyo3 extension (see docs/python.md)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Protocol, Sequence, Tuple, Union

_Path = Union[str, PathLike[str]]
_Readings = Union[Dict[str, Union[bool, Tuple[bool, float]]], Sequence[Tuple[Any, ...]]]

class CheckError(ValueError):
    diagnostics: List[Diagnostic]

class DemoError(ValueError):
    code: str
    file: str
    line: Optional[int]
    field: str
    hint: Optional[str]

class PlanError(RuntimeError):
    status: str

class ExecutorError(RuntimeError): ...

class Label:
    file: str
    line: int
    column: int
    end_line: int
    end_column: int
    message: str

class Diagnostic:
    code: str
    severity: str
    message: str
    file: str
    line: int
    column: int
    end_line: int
    end_column: int
    label: str
    help: Optional[str]
    labels: List[Label]
    suggestion: Optional[Tuple[str, Label]]

class Type:
    name: str
    parents: List[str]

class Parameter:
    name: str
    types: List[str]

class Predicate:
    name: str
    parameters: List[Parameter]
    kind: str
    derived: bool
    doc: Optional[str]

class Object:
    name: str
    types: List[str]

class Behavior:
    name: str
    keyword: str
    parameters: List[Parameter]
    preconditions: Dict[int, str]
    effect: str
    body: Optional[List[str]]
    shape: Optional[str]
    doc: Optional[str]

class Domain:
    @staticmethod
    def load(path: _Path) -> Domain: ...
    @staticmethod
    def parse(text: str, path: str = "<string>") -> Domain: ...
    name: str
    path: str
    text: str
    requirements: List[str]
    types: List[Type]
    predicates: List[Predicate]
    behaviors: List[Behavior]
    constants: List[Object]
    diagnostics: List[Diagnostic]
    def behavior(self, name: str) -> Optional[Behavior]: ...
    def predicate(self, name: str) -> Optional[Predicate]: ...
    def to_json(self) -> Dict[str, Any]: ...

class Problem:
    @staticmethod
    def load(path: _Path, domain: Domain) -> Problem: ...
    @staticmethod
    def parse(text: str, domain: Domain, path: str = "<string>") -> Problem: ...
    name: str
    domain: Domain
    objects: List[Object]
    init: List[str]
    goal: str
    diagnostics: List[Diagnostic]
    def to_json(self) -> Dict[str, Any]: ...

class Validation:
    valid: bool
    steps_executed: int
    cost: int
    failure: Optional[Dict[str, Any]]
    message: Optional[str]
    level2_unmet: List[Dict[str, Any]]
    warnings: List[str]
    final_state: List[str]
    def to_dict(self) -> Dict[str, Any]: ...
    def __bool__(self) -> bool: ...

def plan(
    domain: Domain,
    problem: Problem,
    *,
    search: str = "portfolio",
    heuristic: str = "ff",
    time_limit: Optional[float] = None,
    memory_limit_mb: Optional[int] = None,
    all_levels: bool = False,
    keep_redundant: bool = False,
) -> List[str]: ...
def validate(domain: Domain, problem: Problem, steps: Union[str, Sequence[str]], *, all_levels: bool = False) -> Validation: ...
def verify(
    domain: Domain,
    demos: Union[_Path, Sequence[_Path]],
    *,
    problem: Optional[Problem] = None,
    threshold: float = 0.2,
    keep_going: bool = False,
    primitives: bool = True,
) -> Dict[str, Any]: ...
def verify_texts(
    domain: Domain,
    texts: Sequence[str],
    *,
    problem: Optional[Problem] = None,
    threshold: float = 0.2,
    keep_going: bool = False,
    primitives: bool = True,
    source: Union[str, Sequence[str], None] = None,
    lines: Optional[Sequence[Optional[int]]] = None,
) -> Dict[str, Any]: ...
def merge_verify_reports(reports: Sequence[Dict[str, Any]]) -> Dict[str, Any]: ...
def annotate_columns(domain: Domain, demos: Any, **options: Any) -> Dict[str, Any]: ...
def annotate_texts_columns(domain: Domain, texts: Sequence[str], **options: Any) -> Dict[str, Any]: ...
def segment(
    stream: Optional[_Path] = None,
    *,
    text: Optional[str] = None,
    format: Optional[str] = None,
    open_width: Optional[float] = None,
    closed_width: Optional[float] = None,
    tolerance: Optional[float] = None,
    min_rows: int = 1,
) -> List[Dict[str, Any]]: ...

class Tensor:
    shape: Tuple[int, ...]
    data: List[float]
    def tobytes(self) -> bytes: ...
    def __len__(self) -> int: ...

class Observation:
    frame: int
    features: Dict[str, Tensor]
    atoms: Dict[str, bool]
    readings: List[Tuple[str, bool, float]]
    def feature(self, name: str) -> Optional[Tensor]: ...

class RunReport:
    stop: str
    detail: str
    replans: int
    steps: int
    belief: List[str]
    trace: Dict[str, Any]
    success: Optional[bool]
    physics_steps: int

class Decision:
    """What the robot loop does next (``Episode.step``'s answer)."""

    kind: str  # "act" | "observe" | "stop"
    action: Optional[Union[str, List[float]]]  # "act": "(behavior arg ...)" or a command
    behavior: Optional[str]  # the running behavior's call
    behavior_done: bool  # this action is its policy's last
    stop: Optional[str]  # "stop": "goal" | "dead_end" | "budget"
    detail: Optional[str]  # "stop": why, in words

class Episode:
    """One episode stepped from Python: step(observation) -> Decision, then finish()."""

    id: str
    belief: List[str]
    current_behavior: Optional[str]
    behaviors_started: int
    stopped: bool
    def step(self, observation: Union[Observation, Dict[str, Any]]) -> Decision: ...
    def finish(self) -> RunReport: ...

class SymbolicEnvironment:
    """The built-in symbolic world (``Executor.symbolic_environment``)."""

    truth: List[str]
    goal_holds: bool
    log: List[str]
    def observe(self) -> Observation: ...
    def step(self, action: Union[str, Sequence[float]]) -> Observation: ...

class Observer(Protocol):
    """Any subset of these methods; each is called as the event happens."""

    def planned(self, record: Dict[str, Any]) -> None: ...
    def behavior_started(self, call: str, frame: int) -> None: ...
    def behavior_ended(self, segment: Dict[str, Any]) -> None: ...
    def stopped(self, stop: str, detail: str) -> None: ...

class Executor:
    def __init__(
        self,
        domain: Domain,
        problem: Problem,
        *,
        perception: Any = None,
        policies: Any = None,
        environment: Any = None,
        geometry: Any = None,
        observer: Any = None,
        max_replans: int = 20,
        max_steps: int = 200,
        max_behavior_steps: int = 100,
        time_limit: float = 30.0,
        max_depth: int = 3,
        min_confidence: float = 0.6,
        confirm_stops: bool = True,
        planner_time_limit: float = 5.0,
        truth: Optional[Problem] = None,
        fault: str = "none",
        fault_rate: float = 0.0,
    ) -> None: ...
    def run(self, id: str = "episode", *, seed: int = 0, observer: Any = None) -> RunReport: ...
    def start(self, id: str = "episode", *, observer: Any = None) -> Episode: ...
    def symbolic_environment(self, *, seed: int = 0) -> SymbolicEnvironment: ...

def sim_episode(scene_path: _Path, problem: Problem, **options: Any) -> RunReport: ...
def sim_demo(scene_path: _Path, problems: Sequence[Problem], **options: Any) -> Dict[str, Any]: ...

class ArtifactsError(ValueError):
    file: str
    line: int
    column: int
    message: str
    help: Optional[str]

def classifier_examples(domain: Domain, demos: Any, labels: Any, demo_ids: Optional[Sequence[str]] = None) -> Dict[str, Dict[str, Any]]: ...
def split_demos(ids: Sequence[str], seed: int = 0, held_out: float = 0.2) -> Tuple[List[str], List[str]]: ...
def check_artifacts(path: _Path, domain: Domain) -> Dict[str, List[str]]: ...
def write_artifacts(path: _Path, domain: Domain, classifiers: Sequence[Tuple[str, str, float, Any, bool]], points: int = 32, header: str = ...) -> Dict[str, List[str]]: ...
def score_artifacts(path: _Path, domain: Domain, demos: Any, load: Any) -> Dict[str, Any]: ...

"""bladec.Executor with Python parts: perception, policies, environment,
geometry; callbacks that raise, return the wrong type, or are slow."""

import threading
import time

import pytest

import bladec
from conftest import ROOT

MAKE_TEA = ROOT / "domains" / "make-tea"


class Passthrough:
    """Perception that reports what the observation's sensors read."""

    def __init__(self):
        self.calls = 0

    def perceive(self, obs):
        self.calls += 1
        return obs.atoms


def test_python_perception_reaches_the_goal(calvin, task6):
    p = Passthrough()
    report = bladec.Executor(calvin, task6, perception=p).run("task6")
    assert report.stop == "goal" and report.success is True and p.calls >= 2
    assert report.trace["outcome"]["stop"] == "goal"
    # Task 6: the block is moved out of the slider's way by a level-2 subplan first.
    behaviors = [s["behavior"] for s in report.trace["segments"]]
    assert behaviors[-1] == "move-slider-left" and len(behaviors) >= 2
    assert any(s.get("for_precondition") for s in report.trace["segments"])
    plain = bladec.Executor(calvin, task6).run("task6")
    assert [s["behavior"] for s in plain.trace["segments"]] == behaviors


def test_perception_readings_forms(calvin, task6):
    class Tuples:
        def perceive(self, obs):
            return [(a, v, 0.9) for a, v, _ in obs.readings]

    assert bladec.Executor(calvin, task6, perception=Tuples()).run().stop == "goal"

    class Unsure:
        # Below min_confidence every reading is unknown: the belief is the prediction.
        def perceive(self, obs):
            return {a: (v, 0.1) for a, v in obs.atoms.items()}

    assert bladec.Executor(calvin, task6, perception=Unsure()).run().stop in ("goal", "budget", "dead_end")


def test_raising_perception_is_an_executor_error(calvin, task6):
    class Broken:
        def perceive(self, obs):
            raise ZeroDivisionError("classifier exploded")

    with pytest.raises(bladec.ExecutorError, match="perception.perceive.*classifier exploded") as e:
        bladec.Executor(calvin, task6, perception=Broken()).run()
    assert isinstance(e.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize(
    "answer,cause,words",
    [
        (42, TypeError, "wrong type"),
        ({"(is-open drawer)": "yes"}, TypeError, "must be a bool"),
        ({"(no-such drawer)": True}, ValueError, "unknown predicate `no-such`"),
        ({"(is-open drawer)": (True, 3.0)}, ValueError, "confidence"),
        ([("(is-open drawer)",)], TypeError, "1 items"),
    ],
)
def test_wrong_return_type_is_a_clear_error(calvin, task6, answer, cause, words):
    class Wrong:
        def perceive(self, obs):
            return answer

    with pytest.raises(bladec.ExecutorError, match=words) as e:
        bladec.Executor(calvin, task6, perception=Wrong()).run()
    assert isinstance(e.value.__cause__, cause)


def test_missing_method_is_caught_up_front(calvin, task6):
    with pytest.raises(TypeError, match="has no `perceive` method"):
        bladec.Executor(calvin, task6, perception=object())
    with pytest.raises(TypeError, match="has no `step` method"):
        bladec.Executor(calvin, task6, environment=type("E", (), {"observe": lambda self: {}})())


def test_slow_perception_ends_on_the_time_budget(calvin, task6):
    class Slow:
        def perceive(self, obs):
            time.sleep(0.2)
            return obs.atoms

    report = bladec.Executor(calvin, task6, perception=Slow(), time_limit=0.3).run()
    assert (report.stop, report.detail) == ("budget", "time budget exhausted")


def test_the_gil_is_released_between_callbacks(calvin, task6):
    ticks = []
    stop = threading.Event()

    def other():
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.001)

    class Counting:
        def perceive(self, obs):
            time.sleep(0.02)  # the other thread runs meanwhile
            return obs.atoms

    t = threading.Thread(target=other)
    t.start()
    try:
        report = bladec.Executor(calvin, task6, perception=Counting()).run()
    finally:
        stop.set()
        t.join()
    assert report.stop == "goal" and len(ticks) > 5


class World:
    """A Python environment over true atoms: behaviors as one-step actions."""

    def __init__(self, domain, problem, executor_atoms):
        self.atoms = dict(executor_atoms)
        self.frame = 0
        self.actions = []

    def observe(self):
        return {"frame": self.frame, "atoms": dict(self.atoms), "features": {"t": [float(self.frame)], "m": ((2, 1), [1.0, 2.0])}}

    def step(self, action):
        self.actions.append(action)
        self.frame += 1
        if action == "(move-slider-left slider table)":
            self.atoms["(is-slider-left slider)"] = True
        return self.observe()


def test_python_environment_and_policies(calvin, task6):
    truth = bladec.Executor(calvin, task6).run()
    first = {a: True for a in task6.init}
    started = []

    class Policies:
        def start(self, call):
            started.append(call)
            return Policy(call)

    class Policy:
        def __init__(self, call):
            self.call = call

        def act(self, obs):
            assert obs.feature("t").data == [float(obs.frame)] and obs.features["m"].shape == (2, 1)
            return self.call, True

    class Sees:
        def perceive(self, obs):
            return obs.atoms

    env = World(calvin, task6, first)
    report = bladec.Executor(calvin, task6, environment=env, policies=Policies(), perception=Sees(), max_steps=10).run()
    # Every step the environment got is the call of the policy started for it, in order.
    assert env.actions and env.actions == started[: len(env.actions)] and len(started) - len(env.actions) <= 1
    assert report.success is None and report.steps == len(env.actions)
    assert truth.success


def test_policy_and_environment_errors(calvin, task6):
    class BadPolicies:
        def start(self, call):
            return self

        def act(self, obs):
            return "(fly-away)", True

    with pytest.raises(bladec.ExecutorError, match="unknown behavior `fly-away`"):
        bladec.Executor(calvin, task6, policies=BadPolicies()).run()

    class NoFrame:
        def observe(self):
            return {"atoms": {}}

        def step(self, action):
            return self.observe()

    with pytest.raises(bladec.ExecutorError, match="no `frame`"):
        bladec.Executor(calvin, task6, environment=NoFrame()).run()


def test_geometry_oracle(calvin, task6):
    asked = []

    class Oracle:
        def evaluate(self, atom, obs):
            asked.append(atom)
            return None

    assert bladec.Executor(calvin, task6, geometry=Oracle()).run().stop == "goal"

    class Raises:
        def evaluate(self, atom, obs):
            raise RuntimeError("no depth image")

    with pytest.raises(bladec.ExecutorError, match="no depth image"):
        bladec.Executor(calvin, task6, geometry=Raises()).run()


def test_truth_and_faults_in_the_symbolic_environment():
    d = bladec.Domain.load(MAKE_TEA / "domain.bpddl")
    p = bladec.Problem.load(MAKE_TEA / "problems" / "task7.bpddl", d)
    truth = bladec.Problem.load(MAKE_TEA / "truth" / "task7.bpddl", d)
    report = bladec.Executor(d, p, truth=truth).run("task7")
    assert report.success and report.replans >= 1
    faulty = bladec.Executor(d, p, truth=truth, fault="fail", fault_rate=0.5)
    first, again = faulty.run(seed=1).trace, faulty.run(seed=1).trace
    # The second episode re-uses the first one's grounding (one executor
    # shares the planner's cache); all else is the seed's.
    assert any(r["reused_grounding"] for r in again["plans"])
    for t in (first, again):
        for r in t["plans"]:
            del r["reused_grounding"]
    assert first == again and first["faults"]
    with pytest.raises(ValueError, match="unknown fault"):
        bladec.Executor(d, p, fault="meteor")


def test_perception_timing_hook_takes_the_episode_path(calvin, task6):
    """bench/python.sh times perceptions with this: the same path as an episode."""
    seen = []

    class Counting:
        def perceive(self, obs):
            seen.append(len(obs.atoms))
            return obs.atoms

    ex = bladec.Executor(calvin, task6)
    assert ex._time_perception(Counting(), 3) >= 0 and ex._time_perception(None, 3) >= 0
    # One warm-up call, then the timed ones, each with the world's observation.
    assert seen == [len(ex.symbolic_environment().observe().atoms)] * 4
    seen.clear()
    ex._time_perception(Counting(), 1, every_atom=True)
    # Every well-typed ground atom of every predicate: more than the world reports.
    assert len(seen) == 2 and seen[0] > len(ex.symbolic_environment().observe().atoms)

    class Wrong:
        def perceive(self, obs):
            return 7

    with pytest.raises(bladec.ExecutorError, match="wrong type"):
        ex._time_perception(Wrong(), 3)

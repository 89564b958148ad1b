"""The step-wise executor: Executor.start -> Episode.step(observation) ->
Decision (act / observe / stop) -> Episode.finish(), with an observer;
parts and observers that raise, return the wrong type, or are slow."""

import time

import pytest

import bladec
from conftest import ROOT

MAKE_TEA = ROOT / "domains" / "make-tea"


def drive(episode, env, limit=1000):
    """The robot stack's loop: decisions until the stop, the actions applied to env."""
    decisions = []
    obs = env.observe()
    for _ in range(limit):
        d = episode.step(obs)
        decisions.append(d)
        if d.kind == "act":
            obs = env.step(d.action)
        elif d.kind == "observe":
            obs = env.observe()
        else:
            return decisions
    raise AssertionError("no stop within the limit")


class Log:
    """An observer with every method."""

    def __init__(self):
        self.events = []

    def planned(self, record):
        self.events.append(("planned", record["status"], tuple(record["plan"])))

    def behavior_started(self, call, frame):
        self.events.append(("started", call, frame))

    def behavior_ended(self, segment):
        self.events.append(("ended", segment["behavior"], segment["start"], segment["end"]))

    def stopped(self, stop, detail):
        self.events.append(("stopped", stop, detail))


def test_stepping_equals_the_whole_episode(calvin, task6):
    ex = bladec.Executor(calvin, task6)
    whole = ex.run("task6")
    env = ex.symbolic_environment()
    ep = ex.start("task6")
    decisions = drive(ep, env)
    assert [d.kind for d in decisions].count("stop") == 1 and decisions[-1].stop == "goal"
    acts = [d for d in decisions if d.kind == "act"]
    # The one-step policies act with the behavior itself, done at once.
    assert all(d.action == d.behavior and d.behavior_done for d in acts)
    # The stop is confirmed by a second look without acting.
    assert decisions[-2].kind == "observe"
    assert env.goal_holds and ep.stopped
    report = ep.finish()
    assert (report.stop, report.detail, report.success) == ("goal", "the goal holds", None)
    assert report.trace["segments"] == whole.trace["segments"]
    assert [s["behavior"] for s in report.trace["segments"]] == [a.action[1:-1].split()[0] for a in acts]
    with pytest.raises(bladec.ExecutorError, match="already finished"):
        ep.finish()
    with pytest.raises(bladec.ExecutorError, match="finished"):
        ep.step(env.observe())


def test_episode_state_between_steps(calvin, task6):
    ex = bladec.Executor(calvin, task6)
    env = ex.symbolic_environment()
    ep = ex.start("state")
    assert ep.behaviors_started == 0 and ep.current_behavior is None and not ep.stopped
    d = ep.step(env.observe())
    assert d.kind == "act" and ep.current_behavior == d.behavior and ep.behaviors_started == 1
    assert set(task6.init) <= set(ep.belief) or ep.belief
    obs = env.step(d.action)
    assert obs.frame == 1 and "Episode(" in repr(ep)


def test_finishing_early_is_an_interrupted_budget_stop(calvin, task6):
    ex = bladec.Executor(calvin, task6)
    env = ex.symbolic_environment()
    ep = ex.start("early")
    d = ep.step(env.observe())
    assert d.kind == "act"
    report = ep.finish()
    assert (report.stop, report.detail) == ("budget", "the caller ended the episode")
    seg = report.trace["segments"]
    assert len(seg) == 1 and seg[0]["finished"] is False


def test_observer_sees_plans_behaviors_and_the_stop(calvin, task6):
    log = Log()
    ex = bladec.Executor(calvin, task6, observer=log)
    report = ex.run("observed")
    kinds = [e[0] for e in log.events]
    assert kinds[0] == "planned" and kinds[-1] == "stopped" and log.events[-1][1:] == ("goal", "the goal holds")
    started = [e for e in log.events if e[0] == "started"]
    ended = [e for e in log.events if e[0] == "ended"]
    assert [e[1] for e in started] == ["(" + " ".join([s["behavior"], *s["args"]]) + ")" for s in report.trace["segments"]]
    assert [(e[1], e[2], e[3]) for e in ended] == [(s["behavior"], s["start"], s["end"]) for s in report.trace["segments"]]
    assert kinds.count("planned") == len(report.trace["plans"])
    # Each start comes before its end.
    for s, e in zip(started, ended):
        assert log.events.index(s) < log.events.index(e)
    # The same events step by step, with an observer given to start() alone.
    log2 = Log()
    drive(bladec.Executor(calvin, task6).start("observed", observer=log2), ex.symbolic_environment())
    assert log2.events == log.events


def test_observer_with_some_methods_and_a_wrong_one(calvin, task6):
    class Stops:
        def __init__(self):
            self.seen = []

        def stopped(self, stop, detail):
            self.seen.append(stop)

    s = Stops()
    bladec.Executor(calvin, task6).run(observer=s)
    assert s.seen == ["goal"]
    with pytest.raises(TypeError, match="observer .* has none of the methods"):
        bladec.Executor(calvin, task6, observer=object())
    with pytest.raises(TypeError, match="has none of the methods"):
        bladec.Executor(calvin, task6).start(observer=42)


def test_raising_observer_is_raised_after_the_step(calvin, task6):
    class Bad:
        def behavior_started(self, call, frame):
            raise KeyError("display gone")

    ex = bladec.Executor(calvin, task6)
    with pytest.raises(bladec.ExecutorError, match="observer.behavior_started.*display gone") as e:
        ex.run(observer=Bad())
    assert isinstance(e.value.__cause__, KeyError)
    env = ex.symbolic_environment()
    ep = ex.start(observer=Bad())
    with pytest.raises(bladec.ExecutorError, match="display gone"):
        ep.step(env.observe())
    # A failed episode takes no more steps, but still reports what ran.
    with pytest.raises(bladec.ExecutorError, match="failed at an earlier step"):
        ep.step(env.observe())
    assert ep.finish().stop == "budget"


def test_raising_and_wrong_perception_in_a_step(calvin, task6):
    class Broken:
        def perceive(self, obs):
            raise ZeroDivisionError("classifier exploded")

    ex = bladec.Executor(calvin, task6, perception=Broken())
    ep = ex.start()
    with pytest.raises(bladec.ExecutorError, match="perception.perceive.*classifier exploded") as e:
        ep.step(ex.symbolic_environment().observe())
    assert isinstance(e.value.__cause__, ZeroDivisionError)

    class Wrong:
        def perceive(self, obs):
            return ["(is-open drawer)"]

    ex = bladec.Executor(calvin, task6, perception=Wrong())
    with pytest.raises(bladec.ExecutorError, match="wrong type") as e:
        ex.start().step(ex.symbolic_environment().observe())
    assert isinstance(e.value.__cause__, TypeError)


def test_policy_that_returns_the_wrong_type_in_a_step(calvin, task6):
    class NoAct:
        def start(self, call):
            return object()

    ex = bladec.Executor(calvin, task6, policies=NoAct())
    with pytest.raises(bladec.ExecutorError, match="has no `act` method"):
        ex.start().step(ex.symbolic_environment().observe())

    class Numbers:
        def start(self, call):
            return self

        def act(self, obs):
            return [0.1, 0.2, 0.3], False

    ex = bladec.Executor(calvin, task6, policies=Numbers(), max_behavior_steps=3)
    ep = ex.start()
    d = ep.step(ex.symbolic_environment().observe())
    # A command for the robot: a list of floats, the behavior still running.
    assert d.kind == "act" and d.action == pytest.approx([0.1, 0.2, 0.3]) and not d.behavior_done


def test_malformed_observation_leaves_the_episode_usable(calvin, task6):
    ex = bladec.Executor(calvin, task6)
    env = ex.symbolic_environment()
    ep = ex.start()
    with pytest.raises(TypeError, match="no `frame`"):
        ep.step({"atoms": {}})
    with pytest.raises(ValueError, match="unknown predicate `nope`"):
        ep.step({"frame": 0, "atoms": {"(nope)": True}})
    with pytest.raises(TypeError, match="expected a bladec.Observation or a dict"):
        ep.step("frame 0")
    assert drive(ep, env)[-1].stop == "goal"


def test_dict_observations_and_a_python_world(calvin, task6):
    """A robot stack's own loop: observations as dicts, actions applied by hand."""
    atoms = {a: True for a in task6.init}
    ex = bladec.Executor(calvin, task6)
    ep = ex.start("dicts")
    frame, d = 0, ep.step({"frame": 0, "atoms": dict(atoms)})
    while d.kind != "stop":
        if d.kind == "act":
            frame += 1
            if d.action == "(move-slider-left slider table)":
                atoms["(is-slider-left slider)"] = True
        d = ep.step({"frame": frame, "atoms": dict(atoms)})
    assert d.stop in ("goal", "dead_end", "budget") and ep.finish().steps == frame


def test_slow_perception_in_steps_ends_on_the_time_budget(calvin, task6):
    class Slow:
        def perceive(self, obs):
            time.sleep(0.2)
            return obs.atoms

    ex = bladec.Executor(calvin, task6, perception=Slow(), time_limit=0.3)
    decisions = drive(ex.start(), ex.symbolic_environment())
    assert (decisions[-1].stop, decisions[-1].detail) == ("budget", "time budget exhausted")


def test_faulty_world_step_by_step_is_seeded():
    d = bladec.Domain.load(MAKE_TEA / "domain.bpddl")
    p = bladec.Problem.load(MAKE_TEA / "problems" / "task7.bpddl", d)
    truth = bladec.Problem.load(MAKE_TEA / "truth" / "task7.bpddl", d)
    ex = bladec.Executor(d, p, truth=truth, fault="fail", fault_rate=0.5)
    whole = ex.run("t7", seed=3)
    env = ex.symbolic_environment(seed=3)
    ep = ex.start("t7")
    drive(ep, env)
    stepped = ep.finish()
    assert stepped.trace["segments"] == whole.trace["segments"]
    assert env.log == whole.trace["faults"] and env.log
    assert env.goal_holds == whole.success

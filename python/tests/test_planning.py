"""plan and validate."""

import pytest

import bladec
from conftest import CALVIN


def test_plan_task6_and_validate(calvin, task6, cli):
    steps = bladec.plan(calvin, task6, time_limit=10)
    assert steps and all(s.startswith("(") for s in steps)
    out = cli("plan", CALVIN / "domain.bpddl", CALVIN / "problems" / "task6.bpddl").stdout
    assert steps == [line for line in out.splitlines() if line.startswith("(")]
    v = bladec.validate(calvin, task6, steps)
    assert v.valid and bool(v) and v.steps_executed == len(steps) and v.failure is None
    assert v.to_dict()["valid"] is True


@pytest.mark.parametrize(
    "search,heuristic",
    [("portfolio", "ff"), ("ff", "ff"), ("gbfs", "add"), ("astar", "max"), ("astar", "blind"), ("lama", "ff"), ("bfws", "ff")],
)
def test_every_search_gives_valid_plans(calvin, search, heuristic):
    for n in range(1, 7):
        p = bladec.Problem.load(CALVIN / "problems" / f"task{n}.bpddl", calvin)
        steps = bladec.plan(calvin, p, search=search, heuristic=heuristic, time_limit=30)
        assert bladec.validate(calvin, p, steps).valid, (n, steps)


def test_invalid_plans_say_why(calvin, task6):
    v = bladec.validate(calvin, task6, ["(open-drawer nothing)"])
    assert not v.valid and v.failure["kind"] == "unknown_object" and "unknown object `nothing`" in v.message
    v = bladec.validate(calvin, task6, "")
    assert not v.valid and v.failure["kind"] == "goal_not_reached"
    with pytest.raises(ValueError, match="plan line 1"):
        bladec.validate(calvin, task6, "(open-drawer (nested))")
    with pytest.raises(TypeError, match="plan step must be a str"):
        bladec.validate(calvin, task6, [1, 2])


def test_bad_options_and_unsolvable(calvin):
    p = bladec.Problem.load(CALVIN / "problems" / "task1.bpddl", calvin)
    with pytest.raises(ValueError, match="unknown search"):
        bladec.plan(calvin, p, search="dfs")
    with pytest.raises(ValueError, match="time_limit must be a positive"):
        bladec.plan(calvin, p, time_limit=-1)
    with pytest.raises(bladec.PlanError, match="lmcut heuristic is not admissible") as e:
        bladec.plan(calvin, p, search="astar", heuristic="lmcut")
    assert e.value.status == "error"
    d = bladec.Domain.parse("(define (domain u) (:predicates (p) (q)) (:action a :parameters () :precondition (q) :effect (p)))")
    u = bladec.Problem.parse("(define (problem u1) (:domain u) (:init) (:goal (p)))", d)
    with pytest.raises(bladec.PlanError) as e:
        bladec.plan(d, u)
    assert e.value.status == "unsolvable"

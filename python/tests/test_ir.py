"""Domains and problems as Python objects; diagnostics on a failed load."""

import re

import pytest

import bladec
from conftest import CALVIN, ROOT


def test_calvin_ir(calvin):
    assert calvin.name == "calvin"
    # Every behavior the file declares (the paper's 21 and those added since).
    declared = re.findall(r"^\s*\(:(?:behavior|action|mechanism)\s", (CALVIN / "domain.bpddl").read_text(), re.M)
    assert len(calvin.behaviors) == len(declared) >= 21
    lift = calvin.behavior("lift-block-table")
    assert [p.name for p in lift.parameters] == ["?block", "?table"]
    assert lift.body == ["(grasp ?block ?table)", "(move ?block)"]
    assert 1 in lift.preconditions and "(is-on ?block ?table)" in lift.preconditions[1]
    assert lift.keyword in ("action", "behavior", "mechanism")
    kinds = {p.name: p.kind for p in calvin.predicates}
    assert kinds["is-blocking"] == "geometric"
    assert "visibility" in kinds.values()
    assert {t.name for t in calvin.types} >= {"object", "item"}
    assert calvin.predicate("no-such-predicate") is None
    assert calvin.to_json()["actions"][0]["arity"] == 2


def test_problem_objects_init_goal(calvin, task6):
    assert task6.name.startswith("calvin") or task6.name
    names = {o.name for o in task6.objects}
    assert {"slider", "table", "pink-block"} <= names
    assert "(is-slider slider)" in task6.init
    assert task6.goal.startswith("(")
    assert task6.domain.name == "calvin"


def test_check_error_carries_diagnostics():
    # The paper's listing as published: ten uses of the undeclared `is-lifted`.
    with pytest.raises(bladec.CheckError) as e:
        bladec.Domain.load(ROOT / "tests" / "data" / "calvin-listing.bpddl")
    diags = e.value.diagnostics
    e0101 = [d for d in diags if d.code == "E0101"]
    assert len(e0101) == 10
    first = e0101[0]
    assert first.severity == "error"
    assert first.message == "undeclared predicate `is-lifted`"
    assert (first.line, first.column) == (39, 85)
    assert first.file.endswith("calvin-listing.bpddl")
    assert first.help == "did you mean `lifted`?"
    assert "calvin-listing.bpddl:39:85: error[E0101]: undeclared predicate `is-lifted`" in str(e.value)
    assert str(first).startswith(f"{first.file}:39:85: error[E0101]")


def test_parse_text_and_located_errors():
    with pytest.raises(bladec.CheckError) as e:
        bladec.Domain.parse("(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) :effect (q ?x)))", path="mine.pddl")
    (d,) = [d for d in e.value.diagnostics if d.severity == "error"]
    assert (d.code, d.file, d.line) == ("E0101", "mine.pddl", 1)
    ok = bladec.Domain.parse("(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) :effect (p ?x)))")
    assert ok.path == "<string>" and [b.name for b in ok.behaviors] == ["a"]


def test_missing_file_is_oserror():
    with pytest.raises(OSError, match="no such file"):
        bladec.Domain.load("domains/nowhere/domain.bpddl")


def test_problem_errors_and_other_domain(calvin):
    with pytest.raises(bladec.CheckError) as e:
        bladec.Problem.parse("(define (problem p) (:domain calvin) (:objects x - item) (:init (no-such x)) (:goal (lifted x)))", calvin)
    assert any(d.code == "E0101" for d in e.value.diagnostics)
    other = bladec.Domain.load(CALVIN / "domain.bpddl")
    p = bladec.Problem.load(CALVIN / "problems" / "task1.bpddl", other)
    with pytest.raises(ValueError, match="another domain"):
        bladec.plan(calvin, p)

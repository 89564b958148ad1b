"""Generates the derived-predicate benchmark (PDDL 2.2 axioms): two domains,
problems of growing size, fixed seeds, written to OUT/<domain>/.

  bw-axioms   blocksworld where clear, handempty and the recursive `above`
              are derived; goals mix towers and `above` relations.
  bridges     islands joined by bridges a crew builds; `connected` is the
              transitive closure of built bridges, `isolated` reads it under
              negation (stratum 1); goals ask for connections and isolation.

usage: python3 bench/derived/gen.py OUT
"""
import os
import random
import sys

BW = """(define (domain bw-axioms)
  (:requirements :strips :derived-predicates :negative-preconditions :equality)
  (:predicates (on ?x ?y) (ontable ?x) (holding ?x) (clear ?x) (handempty) (above ?x ?y))
  (:derived (clear ?x) (and (not (holding ?x)) (not (exists (?y) (on ?y ?x)))))
  (:derived (handempty) (not (exists (?x) (holding ?x))))
  (:derived (above ?x ?y) (or (on ?x ?y) (exists (?z) (and (on ?x ?z) (above ?z ?y)))))
  (:action pickup :parameters (?x) :precondition (and (clear ?x) (ontable ?x) (handempty)) :effect (and (not (ontable ?x)) (holding ?x)))
  (:action putdown :parameters (?x) :precondition (holding ?x) :effect (and (not (holding ?x)) (ontable ?x)))
  (:action stack :parameters (?x ?y) :precondition (and (holding ?x) (clear ?y) (not (= ?x ?y))) :effect (and (not (holding ?x)) (on ?x ?y)))
  (:action unstack :parameters (?x ?y) :precondition (and (on ?x ?y) (clear ?x) (handempty)) :effect (and (holding ?x) (not (on ?x ?y)))))
"""

BRIDGES = """(define (domain bridges)
  (:requirements :typing :derived-predicates :negative-preconditions)
  (:types island)
  (:predicates (crew-at ?i - island) (site ?a ?b - island) (bridge ?a ?b - island)
               (connected ?a ?b - island) (isolated ?a - island) (closed ?a - island))
  (:derived (connected ?a ?b) (or (bridge ?a ?b) (bridge ?b ?a)
                                   (exists (?c - island) (and (or (bridge ?a ?c) (bridge ?c ?a)) (connected ?c ?b)))))
  (:derived (isolated ?a) (forall (?b - island) (not (connected ?a ?b))))
  (:action build :parameters (?a ?b - island)
    :precondition (and (crew-at ?a) (site ?a ?b) (not (closed ?b)) (not (bridge ?a ?b)))
    :effect (bridge ?a ?b))
  (:action cross :parameters (?a ?b - island)
    :precondition (and (crew-at ?a) (connected ?a ?b))
    :effect (and (crew-at ?b) (not (crew-at ?a))))
  (:action sail :parameters (?a ?b - island)
    :precondition (and (crew-at ?a) (isolated ?a) (site ?a ?b))
    :effect (and (crew-at ?b) (not (crew-at ?a))))
  (:action demolish :parameters (?a ?b - island)
    :precondition (and (crew-at ?a) (bridge ?a ?b))
    :effect (not (bridge ?a ?b))))
"""


def towers(blocks, rng):
    b = blocks[:]
    rng.shuffle(b)
    out = []
    while b:
        k = rng.randint(1, min(6, len(b)))
        out.append(b[:k])
        b = b[k:]
    return out


def bw(n, seed):
    rng = random.Random(seed)
    bs = [f"b{i}" for i in range(n)]
    init, goal = [], []
    for t in towers(bs, rng):
        init.append(f"(ontable {t[0]})")
        init += [f"(on {t[i]} {t[i - 1]})" for i in range(1, len(t))]
    for t in towers(bs, rng):
        goal += [f"(on {t[i]} {t[i - 1]})" for i in range(1, len(t)) if rng.random() < 0.7]
        if len(t) >= 3:
            goal.append(f"(above {t[-1]} {t[0]})")
    return f"(define (problem bw-axioms-{n}) (:domain bw-axioms)\n  (:objects {' '.join(bs)})\n  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n"


def bridges(n, seed):
    rng = random.Random(seed)
    isl = [f"i{k}" for k in range(n)]
    sites = set()
    for k in range(1, n):
        j = rng.randrange(k)
        sites.add((isl[j], isl[k]))
        sites.add((isl[k], isl[j]))
    for _ in range(n):
        a, b = rng.sample(isl, 2)
        sites.add((a, b))
    init = ["(crew-at i0)"] + [f"(site {a} {b})" for a, b in sorted(sites)]
    far = rng.sample(isl[1:], min(4, n - 1))
    goal = [f"(connected i0 {x})" for x in far[:-1]] + [f"(crew-at {far[-1]})"]
    return f"(define (problem bridges-{n}) (:domain bridges)\n  (:objects {' '.join(isl)} - island)\n  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n"


def main(out):
    for name, text, gen, sizes in (("bw-axioms", BW, bw, (8, 12, 16, 20, 25, 30)), ("bridges", BRIDGES, bridges, (8, 12, 16, 24, 32, 40))):
        d = os.path.join(out, name)
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "domain.pddl"), "w") as f:
            f.write(text)
        for i, n in enumerate(sizes, 1):
            with open(os.path.join(d, f"p{i:02d}.pddl"), "w") as f:
                f.write(gen(n, 1000 + i))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/bench-derived")

#!/usr/bin/env python3
"""Tables of bench/learn.sh: held-out F1 of the two label sets (BLADE's
Algorithm 2 and the first/last-frame baseline) and Table 1 / Table 2
success rates with each learned perception and with ground truth, the
paper's numbers beside ours.

usage: learn_tables.py OUT N SEED EPOCHS
"""
import json
import re
import sys

out, n, seed, epochs = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
PAPER_F1_GAIN = {"overall": 20.7, "unary": 16.3, "binary": 38.6}
PAPER = {  # Table 1 (BLADE learned, BLADE GT) and Table 2 (first/last baseline)
    "blade": {"Abstract Goal": 68.33, "Geometric Constraint": 26.67, "Partial Observability": 75.83},
    "truth": {"Abstract Goal": 76.11, "Geometric Constraint": 56.67, "Partial Observability": 70.00},
    "first-last": {"Abstract Goal": 33.89, "Geometric Constraint": 9.17, "Partial Observability": 3.33},
}
CATS = ["Abstract Goal", "Geometric Constraint", "Partial Observability"]


def report(labels):
    return json.load(open(f"{out}/{labels}/report.json"))


def seconds(name):
    try:
        return int(open(f"{out}/{name}.seconds").read()) / 1000.0
    except OSError:
        return float("nan")


def categories(name):
    rows = {}
    for line in open(f"{out}/eval-{name}.txt"):
        m = re.match(r"^(.+?)\s+all\s+([\d.]+) ± ([\d.]+)\s+([\d.]+)\s+([\d.]+)", line)
        if m:
            rows[m.group(1).strip()] = (float(m.group(2)), float(m.group(3)), float(m.group(4)))
    return rows


blade, fl = report("blade"), report("first-last")
print(f"CALVIN, {n} demos (seed {seed}), {blade['demos']['train']} for training and {blade['demos']['test']} held out (the same for both label sets), "
      f"{epochs} epochs, {blade['device']}\n")
print("| held-out F1 vs ground truth | first/last frames | BLADE (Algorithm 2) | gain | paper's gain |")
print("|---|---:|---:|---:|---:|")
for key, label in [("overall", "overall"), ("unary", "object states (unary)"), ("binary", "relations (binary)")]:
    a, b = fl[key]["f1"], blade[key]["f1"]
    print(f"| {label} | {a:.3f} | {b:.3f} | {100 * (b - a):+.1f} | +{PAPER_F1_GAIN[key]} |")
# The rows above sum the counts of every classifier (micro F1), so the
# predicates with the most atoms weigh most (is-blocking: every block
# against the door, at every frame); the macro rows weigh each predicate
# once.
def macro(rep, arity):
    f1s = [p["test"]["f1"] for p in rep["predicates"] if p.get("test") and (arity is None or (p["arity"] == 1) == (arity == 1))]
    return sum(f1s) / len(f1s) if f1s else float("nan")
for arity, label in [(None, "macro: mean over predicates"), (1, "macro: object states"), (2, "macro: relations")]:
    a, b = macro(fl, arity), macro(blade, arity)
    print(f"| {label} | {a:.3f} | {b:.3f} | {100 * (b - a):+.1f} | |")
print()
print("| predicate | first/last labels +/- | F1 | BLADE labels +/- | F1 |")
print("|---|---:|---:|---:|---:|")
byname = {p["name"]: p for p in fl["predicates"]}
for p in blade["predicates"]:
    q = byname.get(p["name"], {})
    f = lambda r: f"{r['test']['f1']:.3f}" if r.get("test") else "not trained"
    lab = lambda r: f"{r['labels']['positive']}/{r['labels']['negative']}" if r else "-"
    print(f"| {p['name']} | {lab(q)} | {f(q) if q else '-'} | {lab(p)} | {f(p)} |")
print()
print(f"training time: BLADE labels {seconds('train-blade'):.0f} s, first/last labels {seconds('train-first-last'):.0f} s; "
      f"perception {blade['perception_ms']:.2f} ms per CALVIN state (all classifiers, batched)")
print()
evals = {name: categories(name) for name in ["blade", "first-last", "truth"]}
print("| success (%) per category | " + " | ".join(CATS) + " |")
print("|---|" + "---:|" * len(CATS))
for name, label in [("first-last", "first/last labels, learned"), ("blade", "BLADE labels, learned"), ("truth", "ground truth")]:
    ours = " | ".join(f"{evals[name][c][0]:.1f} ± {evals[name][c][1]:.1f}" if c in evals[name] else "-" for c in CATS)
    paper = " | ".join(f"{PAPER[name][c]:.1f}" for c in CATS)
    print(f"| ours: {label} | {ours} |")
    print(f"| paper: {label} | {paper} |")

#!/usr/bin/env python3
"""Tables of bench/policy.sh: per behavior, what the policy was trained on
and how well its sampled actions match held-out demos; per task, success
with scripted and learned policies (and with learned perception when a
classifier manifest was given), the ratio learned / scripted, beside the
paper's Table 1; the training time, its memory and the machine's load.

usage: policy_tables.py OUT DEMOS SEED EPOCHS STATES SEEDS
"""
import json
import os
import re
import sys

out, demos, seed, epochs, states, seeds = sys.argv[1:7]
# Table 1 of the paper: BLADE with learned perception and learned policies, per category.
PAPER = {"Abstract Goal": 68.3, "Geometric Constraint": 26.7, "Partial Observability": 75.8}
SETTINGS = [
    ("scripted", "scripted policies, true perception"),
    ("learned", "learned policies, true perception"),
    ("scripted-classifiers", "scripted policies, learned perception"),
    ("learned-classifiers", "learned policies, learned perception"),
]


def load_eval(name):
    path = f"{out}/eval-{name}.json"
    if not os.path.exists(path):
        return None
    return {t["task"]: t for t in json.load(open(path))["tasks"]}


def time_v(path):
    """Wall clock (s) and peak memory (MiB) from /usr/bin/time -v."""
    wall, rss = float("nan"), float("nan")
    for line in open(path):
        line = line.strip()
        m = re.match(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (.+)", line)
        if m:
            parts = [float(p) for p in m.group(1).split(":")]
            wall = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
        m = re.match(r"Maximum resident set size \(kbytes\): (\d+)", line)
        if m:
            rss = int(m.group(1)) / 1024
    return wall, rss


report = json.load(open(f"{out}/policies/report.json"))
wall, rss = time_v(f"{out}/train.time")
load = [open(f"{out}/load.{w}").read().strip() for w in ("before", "after")]
n_demos = report["demos"]["train"] + report["demos"]["held_out"]
print(f"CALVIN, {n_demos} demos from {demos} ({report['demos']['train']} for training, {report['demos']['held_out']} held out by demo), "
      f"seed {report['seed']}, {report['epochs']} epochs, {report['device']}, {os.cpu_count()} cores; "
      f"training {wall:.0f} s wall clock ({wall / 60:.1f} min), peak memory {rss:.0f} MiB; load average (1/5/15 min) {load[0]} before, {load[1]} after\n")

print("| behavior | segments train/held | frames train | action MSE fit | held out | constant | done agreement held out |")
print("|---|---:|---:|---:|---:|---:|---:|")
for b in report["behaviors"]:
    held = b.get("held_out")
    h = f"{held['mse']:.4f}" if held else "-"
    c = f"{(held or b['fit'])['constant_mse']:.4f}"
    d = f"{100 * held['done_accuracy']:.1f}%" if held else "-"
    print(f"| {b['behavior']} | {b['segments']['train']}/{b['segments']['held_out']} | {b['frames']['train']} | {b['fit']['mse']:.4f} | {h} | {c} | {d} |")
for s in report.get("skipped", []):
    if s.get("reason", "").startswith("all"):
        print(f"\nnot trained: {s['behavior']}: {s['reason']}")
print()

evals = {name: load_eval(name) for name, _ in SETTINGS}
present = [(n, label) for n, label in SETTINGS if evals[n] is not None]
print(f"Tasks, {states} initial states x {seeds} seeds each (success %; ratio: learned / scripted policies under the same perception):\n")
head = "| task | category | " + " | ".join(label for _, label in present) + " | ratio (true perception) |"
if evals["learned-classifiers"] is not None:
    head += " ratio (learned perception) |"
head += " paper (BLADE, Table 1) |"
print(head)
print("|" + "---|" * (head.count("|") - 1))


def ratio(a, b):
    return "-" if b == 0 else f"{a / b:.2f}"


for task, base in evals["scripted"].items():
    cells = [f"{100 * evals[n][task]['success_rate']:.1f}" for n, _ in present]
    row = f"| {task} | {base['category']} | " + " | ".join(cells)
    row += f" | {ratio(evals['learned'][task]['successes'], base['successes'])}" if evals["learned"] else " | -"
    if evals["learned-classifiers"] is not None:
        row += f" | {ratio(evals['learned-classifiers'][task]['successes'], evals['scripted-classifiers'][task]['successes'])}"
    row += f" | {PAPER.get(base['category'], float('nan')):.1f} |"
    print(row)
print()
print("| category | " + " | ".join(label for _, label in present) + " | paper (BLADE, Table 1) |")
print("|" + "---|" * (len(present) + 2))
for cat, paper in PAPER.items():
    cells = []
    for n, _ in present:
        rows = [t for t in evals[n].values() if t["category"] == cat]
        eps = sum(t["episodes"] for t in rows)
        cells.append(f"{100 * sum(t['successes'] for t in rows) / eps:.1f}" if eps else "-")
    print(f"| {cat} | " + " | ".join(cells) + f" | {paper:.1f} |")
print()
tasks_txt = f"{out}/tasks.txt"
if os.path.exists(tasks_txt):
    print("Learned behaviors' calls (seed 0, true perception) and the first failure of each task, explained:\n")
    print("```")
    print(open(tasks_txt).read().rstrip())
    print("```")

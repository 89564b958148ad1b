"""Optimal planning benchmark: bladec's A* with LM-cut against Fast Downward's
`astar(lmcut())` on the first problems of every IPC domain, same time limit,
one process at a time. Both planners' plans are checked with `bladec
validate`, and their costs must agree (both are optimal); a disagreement is
printed and makes the script exit 1.

usage: python3 bench/optimal.py [BENCH_DIR] [-k PROBLEMS_PER_DOMAIN] [-t SEC]
Peers venv: ../shared/scripts/peers.sh -S sets it up (PEERS_VENV overrides).
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BLADEC = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "bladec")
VENV = os.environ.get("PEERS_VENV", os.path.join(os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "bladec-peers-venv"))
PY = os.path.join(VENV, "bin", "python")


def plan_cost(domain, problem, plan):
    r = subprocess.run([BLADEC, "validate", domain, problem, plan, "--format", "json"], capture_output=True, text=True)
    if r.returncode != 0:
        return None
    import json
    return json.loads(r.stdout).get("cost")


def timed(cmd, limit, cwd=None):
    t = time.perf_counter()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=limit + 10, cwd=cwd)
        code = r.returncode
    except subprocess.TimeoutExpired:
        code = -1
    return code, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bench", nargs="?", default=os.path.join(ROOT, "..", "shared", "benchmarks", "ipc"))
    ap.add_argument("-k", type=int, default=2)
    ap.add_argument("-t", type=int, default=30)
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "bladec"], cwd=ROOT, check=True)
    fd = subprocess.run([PY, "-c", "import os, up_fast_downward as m; print(os.path.join(os.path.dirname(m.__file__), 'downward', 'fast-downward.py'))"], capture_output=True, text=True).stdout.strip()
    work = os.path.join(ROOT, "bench-results", "optimal")
    os.makedirs(work, exist_ok=True)
    rows, bad = [], 0
    for d in sorted(os.listdir(a.bench)):
        dom = os.path.join(a.bench, d, "domain.pddl")
        if not os.path.exists(dom):
            continue
        probs = sorted(p for p in os.listdir(os.path.join(a.bench, d)) if p.endswith(".pddl") and "domain" not in p)[: a.k]
        for p in probs:
            prob = os.path.join(a.bench, d, p)
            bplan = os.path.join(work, f"{d}-{p}.bladec.plan")
            fplan = os.path.join(work, f"{d}-{p}.fd.plan")
            for f in (bplan, fplan):
                if os.path.exists(f):
                    os.remove(f)
            bc, bt = timed([BLADEC, "plan", "--search", "astar", "--heuristic", "lmcut", "--time-limit", str(a.t), "-o", bplan, dom, prob], a.t)
            fc, ft = timed([PY, fd, "--overall-time-limit", str(a.t), "--plan-file", fplan, dom, prob, "--search", "astar(lmcut())"], a.t, cwd=work)
            bcost = plan_cost(dom, prob, bplan) if bc == 0 else None
            fcost = plan_cost(dom, prob, fplan) if os.path.exists(fplan) else None
            if bcost is not None and fcost is not None and bcost != fcost:
                bad += 1
                print(f"COST MISMATCH {d}/{p}: bladec {bcost} fd {fcost}", file=sys.stderr)
            rows.append((d, p, bcost, bt, fcost, ft))
            print(f"{d}/{p}: bladec {bcost} {bt:.2f}s, fd {fcost} {ft:.2f}s", file=sys.stderr)
    print("| domain | problem | optimal cost | bladec s | FD s |")
    print("|---|---|---:|---:|---:|")
    for d, p, bcost, bt, fcost, ft in rows:
        cost = bcost if bcost is not None else fcost
        print(f"| {d} | {p[:-5]} | {round(cost) if cost is not None else '-'} | {f'{bt:.2f}' if bcost is not None else '-'} | {f'{ft:.2f}' if fcost is not None else '-'} |")
    both = [(bt, ft) for _, _, b, bt, f, ft in rows if b is not None and f is not None]
    solved_b = sum(1 for r in rows if r[2] is not None)
    solved_f = sum(1 for r in rows if r[4] is not None)
    print(f"\nsolved: bladec {solved_b}/{len(rows)}, FD {solved_f}/{len(rows)}; costs agree on all {len(both)} solved by both" if not bad else f"\n{bad} cost mismatches")
    if both:
        print(f"median time on both-solved: bladec {statistics.median(b for b, _ in both):.2f} s, FD {statistics.median(f for _, f in both):.2f} s")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

"""Action elimination benchmark: `bladec plan` on every IPC problem with and
without `--keep-redundant`, same build, runs interleaved. Prints per domain
the problems solved, the summed plan lengths and costs before and after
elimination, and the median search time (which includes elimination) of
both. Every plan is checked with `bladec validate`; an invalid one makes the
script exit 1.

usage: python3 bench/elimination.py [BENCH_DIR] [-t SEC]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BLADEC = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "bladec")


def run(dom, prob, limit, extra):
    with tempfile.NamedTemporaryFile(suffix=".plan", delete=False) as f:
        out = f.name
    try:
        r = subprocess.run([BLADEC, "plan", "--format", "json", "--time-limit", str(limit), "-o", out, *extra, dom, prob], capture_output=True, text=True, timeout=limit + 30)
        if r.returncode != 0:
            return None
        stats = json.loads(r.stdout)["stats"]
        v = subprocess.run([BLADEC, "validate", dom, prob, out, "--format", "json"], capture_output=True, text=True)
        if v.returncode != 0:
            print(f"INVALID PLAN {dom} {prob} {extra}: {v.stdout}{v.stderr}", file=sys.stderr)
            return "invalid"
        cost = json.loads(v.stdout).get("cost")
        with open(out) as f:
            length = sum(1 for line in f if line.strip().startswith("("))
        return length, cost, stats["search_seconds"]
    except subprocess.TimeoutExpired:
        return None
    finally:
        os.remove(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bench", nargs="?", default=os.path.join(ROOT, "..", "shared", "benchmarks", "ipc"))
    ap.add_argument("-t", type=int, default=20)
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "bladec"], cwd=ROOT, check=True)
    print("| domain | solved | steps kept / eliminated | steps removed | cost before / after | median search s (keep / eliminate) |")
    print("|---|---:|---:|---:|---:|---:|")
    invalid = 0
    totals = [0, 0, 0, 0]
    for d in sorted(os.listdir(a.bench)):
        dom = os.path.join(a.bench, d, "domain.pddl")
        if not os.path.exists(dom):
            continue
        probs = sorted(p for p in os.listdir(os.path.join(a.bench, d)) if p.endswith(".pddl") and "domain" not in p)
        rows = []
        for p in probs:
            prob = os.path.join(a.bench, d, p)
            keep = run(dom, prob, a.t, ["--keep-redundant"])
            elim = run(dom, prob, a.t, [])
            if "invalid" in (keep, elim):
                invalid += 1
                continue
            if keep is not None and elim is not None:
                rows.append((keep, elim))
            print(f"{d}/{p}: keep {keep} eliminate {elim}", file=sys.stderr)
        if not rows:
            print(f"| {d} | 0/{len(probs)} | - | - | - | - |")
            continue
        lk, le = sum(k[0] for k, _ in rows), sum(e[0] for _, e in rows)
        ck, ce = round(sum(k[1] or 0 for k, _ in rows)), round(sum(e[1] or 0 for _, e in rows))
        for i, x in enumerate((lk, le, ck, ce)):
            totals[i] += x
        tk = statistics.median(k[2] for k, _ in rows)
        te = statistics.median(e[2] for _, e in rows)
        print(f"| {d} | {len(rows)}/{len(probs)} | {lk} / {le} | {100 * (lk - le) / max(lk, 1):.1f}% | {ck} / {ce} | {tk:.3f} / {te:.3f} |")
    lk, le, ck, ce = totals
    print(f"| all | | {lk} / {le} | {100 * (lk - le) / max(lk, 1):.1f}% | {ck} / {ce} | |")
    sys.exit(1 if invalid else 0)


if __name__ == "__main__":
    main()

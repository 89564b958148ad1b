"""Planner benchmark: bladec against the peers on the same problems.

Runs `bladec plan` on every (domain, problem) of BENCH_DIR with a time
limit, validates every plan with `bladec validate` (an independent check
over the lifted IR), runs the peers through ../shared/scripts/peers.sh in
the same invocation (or reuses a peers.sh output folder with --reuse), and
prints one Markdown table per domain plus a summary: coverage, median wall
time over solved problems, median plan length, median peak memory, and the
ratio of bladec's to Fast Downward's median time on the problems both solve.

usage: python3 bench/planner_bench.py BENCH_DIR [-t SEC] [-p PEERS] [-s PEERS] [--reuse DIR] [--reuse-bladec] [--out DIR]
"""
import argparse
import collections
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BLADEC = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "bladec")


def problems(bench):
    for d in sorted(os.listdir(bench)):
        dom = os.path.join(bench, d, "domain.pddl")
        if not os.path.exists(dom):
            continue
        for p in sorted(os.listdir(os.path.join(bench, d))):
            if p.endswith(".pddl") and "domain" not in p:
                yield d, p[:-5], dom, os.path.join(bench, d, p)


def run_bladec(bench, limit, out):
    rows = []
    os.makedirs(os.path.join(out, "plans"), exist_ok=True)
    for d, p, dom, prob in problems(bench):
        plan = os.path.join(out, "plans", f"{d}-{p}.plan")
        if os.path.exists(plan):
            os.remove(plan)
        stats = os.path.join(out, "time.txt")
        t = time.perf_counter()
        try:
            # /usr/bin/time gives this one process's peak RSS, as peers.sh measures the peers.
            r = subprocess.run(["/usr/bin/time", "-o", stats, "-f", "%M", BLADEC, "plan", "--time-limit", str(limit), "--out", plan, dom, prob], capture_output=True, text=True, timeout=limit + 30)
            code = r.returncode
        except subprocess.TimeoutExpired:
            code = 4
        wall = time.perf_counter() - t
        try:
            rss = int(open(stats).read().split()[-1]) / 1024.0
        except (OSError, ValueError, IndexError):
            rss = float("nan")
        status = {0: "ok", 3: "nosolution", 4: "timeout", 5: "memout"}.get(code, "error")
        length = "NA"
        if code == 0:
            steps = [l for l in open(plan) if l.startswith("(")]
            length = str(len(steps))
            v = subprocess.run([BLADEC, "validate", dom, prob, plan], capture_output=True, text=True)
            if v.returncode != 0:
                status = "invalid"
                print(f"INVALID PLAN {d} {p}: {v.stdout.strip()} {v.stderr.strip()}", file=sys.stderr)
        solved = "1" if status == "ok" else "0"
        rows.append(["bladec", d, p, solved, length, f"{wall:.3f}", f"{rss:.1f}", status])
        print("\t".join(rows[-1]), file=sys.stderr, flush=True)
    return rows


def read_peer_rows(folder):
    rows = []
    path = os.path.join(folder, "results.tsv")
    for line in open(path):
        f = line.rstrip("\n").split("\t")
        if f[0] == "peer":
            continue
        rows.append(f[:8])
    return rows


def med(xs):
    return statistics.median(xs) if xs else None


def fmt(x, unit=""):
    return "-" if x is None else (f"{x:.2f}{unit}" if isinstance(x, float) else f"{x}{unit}")


def summarize(rows):
    by = collections.defaultdict(dict)
    for peer, d, p, solved, length, wall, rss, status in rows:
        if status == "skipped":  # counted as unsolved, never run
            by[(peer, d)][p] = (False, None, float("nan"), None)
            continue
        by[(peer, d)][p] = (solved == "1", None if length == "NA" else int(length), float(wall), None if rss == "NA" else float(rss))
    peers = sorted({r[0] for r in rows}, key=lambda x: (x != "bladec", x))
    domains = sorted({r[1] for r in rows})
    print("| domain | planner | solved | median time (s) | median length | median peak MB | time ratio bladec/FD (both solved) |")
    print("|---|---|---:|---:|---:|---:|---:|")
    totals = collections.defaultdict(lambda: [0, 0, []])
    for d in domains:
        for peer in peers:
            res = by.get((peer, d), {})
            ok = {p: v for p, v in res.items() if v[0]}
            totals[peer][0] += len(ok)
            totals[peer][1] += len(res)
            totals[peer][2].extend(v[2] for v in ok.values())
            ratio = "-"
            if peer == "bladec" and ("fd-ff", d) in by:
                fd = by[("fd-ff", d)]
                both = [p for p in ok if fd.get(p, (False,))[0]]
                if both:
                    ratio = f"{med([ok[p][2] for p in both]) / med([fd[p][2] for p in both]):.2f}"
            print(f"| {d} | {peer} | {len(ok)}/{len(res)} | {fmt(med([v[2] for v in ok.values()]))} | {fmt(med([v[1] for v in ok.values() if v[1] is not None]))} | {fmt(med([v[3] for v in ok.values() if v[3] is not None]))} | {ratio} |")
    print()
    print("| planner | solved | median time over solved (s) |")
    print("|---|---:|---:|")
    for peer in peers:
        s, n, times = totals[peer]
        print(f"| {peer} | {s}/{n} | {fmt(med(times))} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bench")
    ap.add_argument("-t", type=int, default=60)
    ap.add_argument("-p", default="fd-ff,pyperplan-gbf")
    # pyperplan needs minutes per large problem: once it times out on a
    # domain's problem, its larger problems are counted unsolved unrun.
    ap.add_argument("-s", default="pyperplan-gbf", help="peers.sh -s: peers that skip a domain's rest after a timeout")
    ap.add_argument("--reuse", help="a peers.sh output folder to read instead of running the peers")
    ap.add_argument("--reuse-bladec", action="store_true", help="summarize bladec's rows from the last run in --out instead of running it")
    ap.add_argument("--out", default=os.path.join(ROOT, "bench-results", "planner"))
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "bladec"], cwd=ROOT, check=True)
    rows_file = os.path.join(a.out, "bladec.tsv")
    if a.reuse_bladec:
        rows = [l.rstrip("\n").split("\t") for l in open(rows_file)]
    else:
        rows = run_bladec(a.bench, a.t, a.out)
        with open(rows_file + ".tmp", "w") as f:
            f.writelines("\t".join(r) + "\n" for r in rows)
        os.replace(rows_file + ".tmp", rows_file)
    peer_dir = a.reuse
    if not peer_dir and a.p:
        peer_dir = os.path.join(a.out, "peers")
        subprocess.run(["bash", os.path.join(ROOT, "..", "shared", "scripts", "peers.sh"), "-t", str(a.t), "-p", a.p, "-s", a.s, "-o", peer_dir, a.bench], check=False, stdout=subprocess.DEVNULL)
    if peer_dir and os.path.exists(os.path.join(peer_dir, "results.tsv")):
        rows += read_peer_rows(peer_dir)
    summarize(rows)


if __name__ == "__main__":
    main()

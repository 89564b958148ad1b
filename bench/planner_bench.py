"""Planner benchmark: bladec against its peers on the same problems, in one run.

Runs `bladec plan` (release build) on every (domain, problem) of BENCH_DIR
with a time limit, runs the peers through ../shared/scripts/peers.sh in the
same invocation (or reuses a peers.sh output folder with --reuse), checks
every plan of every planner with the independent validator
../shared/scripts/validate.py (unified-planning's, in the peers' venv; it
also gives each plan's cost), and prints one Markdown table per domain plus
a total: coverage, median wall time and median plan cost over the problems
every planner solved, and the ratio of bladec's median time to LAMA-first's
on the problems both solve.

Everyone gets the same skip policy: once a planner times out or runs out of
memory on a domain's problem, its larger problems (version order) count as
unsolved without being run (peers.sh -s all, and the same rule here).

usage: python3 bench/planner_bench.py BENCH_DIR [-t SEC] [-p PEERS] [-d DOMAINS]
           [--bladec NAME=ARGS ...] [--reuse DIR] [--reuse-bladec] [--no-build] [--out DIR]
"""
import argparse
import collections
import json
import os
import re
import shlex
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.join(ROOT, "..", "shared", "scripts")
BLADEC = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "bladec")
VENV = os.environ.get("PEERS_VENV", os.path.join(os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "bladec-peers-venv"))
# The peer the time ratio is taken against (the yardstick).
YARDSTICK = "fd-lama-first"
FIELDS = ["peer", "domain", "problem", "solved", "plan_length", "wall_seconds", "peak_rss_mb", "status", "found_by"]


def vkey(s):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def problems(bench, domains):
    for d in sorted(os.listdir(bench)):
        dom = os.path.join(bench, d, "domain.pddl")
        if not os.path.exists(dom) or (domains and d not in domains):
            continue
        names = [p for p in os.listdir(os.path.join(bench, d)) if p.endswith(".pddl") and "domain" not in p]
        for p in sorted(names, key=vkey):
            yield d, p[:-5], dom, os.path.join(bench, d, p)


def run_bladec(name, extra, bench, domains, limit, out):
    """One row per problem; after a time-out or memory-out the domain's rest is skipped."""
    rows, given_up = [], set()
    for d, p, dom, prob in problems(bench, domains):
        row = dict(peer=name, domain=d, problem=p, solved="0", plan_length="NA", wall_seconds="NA", peak_rss_mb="NA", status="skipped", found_by="")
        if d in given_up:
            rows.append(row)
            continue
        plan_dir = os.path.join(out, "plans", name, d)
        os.makedirs(plan_dir, exist_ok=True)
        plan = os.path.join(plan_dir, f"{p}.plan")
        if os.path.exists(plan):
            os.remove(plan)
        stats = os.path.join(out, f"time-{name}.txt")
        cmd = [BLADEC, "plan", *extra, "--time-limit", str(limit), "--format", "json", "--out", plan, dom, prob]
        t = time.perf_counter()
        try:
            # /usr/bin/time gives this one process's peak RSS, as peers.sh measures the peers.
            r = subprocess.run(["/usr/bin/time", "-o", stats, "-f", "%M", *cmd], capture_output=True, text=True, timeout=limit + 30)
            code, doc = r.returncode, r.stdout
        except subprocess.TimeoutExpired:
            code, doc = 4, ""
        row["wall_seconds"] = f"{time.perf_counter() - t:.3f}"
        try:
            row["peak_rss_mb"] = f"{int(open(stats).read().split()[-1]) / 1024.0:.1f}"
        except (OSError, ValueError, IndexError):
            pass
        try:
            found = json.loads(doc).get("found_by") or ""
        except ValueError:
            found = ""
        row["status"] = {0: "ok", 3: "nosolution", 4: "timeout", 5: "memout"}.get(code, "error")
        if code == 0 and os.path.exists(plan):
            row["solved"] = "1"
            row["plan_length"] = str(sum(1 for line in open(plan) if line.lstrip().startswith("(")))
            row["found_by"] = found
        elif code in (4, 5):
            given_up.add(d)
        rows.append(row)
        print("\t".join(row[f] for f in FIELDS), file=sys.stderr, flush=True)
    return rows


def read_peer_rows(folder):
    rows = []
    with open(os.path.join(folder, "results.tsv")) as f:
        header = f.readline().rstrip("\n").split("\t")
        for line in f:
            row = dict(zip(header, line.rstrip("\n").split("\t")))
            row["found_by"] = ""
            rows.append(row)
    return rows


def validate_all(bench, rows, plan_roots):
    """Runs validate.py once per problem over every planner's plan there.

    Marks invalid plans unsolved (status 'invalid') and records each valid
    plan's cost (its length where the domain has no action costs)."""
    by_problem = collections.defaultdict(list)
    for row in rows:
        if row["solved"] == "1":
            path = os.path.join(plan_roots[row["peer"]], row["peer"], row["domain"], row["problem"] + ".plan")
            by_problem[(row["domain"], row["problem"])].append((row, path))
    python = os.path.join(VENV, "bin", "python")
    for (d, p), runs in sorted(by_problem.items()):
        dom, prob = os.path.join(bench, d, "domain.pddl"), os.path.join(bench, d, p + ".pddl")
        r = subprocess.run([python, os.path.join(SHARED, "validate.py"), dom, prob, *[path for _, path in runs]], capture_output=True, text=True)
        verdicts = {}
        for line in r.stdout.splitlines():
            m = re.match(r"(VALID|INVALID) (\S+)(.*)", line)
            if m:
                verdicts[m.group(2)] = (m.group(1), m.group(3))
        for row, path in runs:
            verdict, rest = verdicts.get(path, ("INVALID", f"no verdict: {r.stdout.strip()} {r.stderr.strip()[-300:]}"))
            if verdict == "VALID":
                m = re.search(r"cost=(\d+)", rest) or re.search(r"length=(\d+)", rest)
                row["cost"] = int(m.group(1)) if m else None
            else:
                row["solved"], row["status"] = "0", "invalid"
                print(f"INVALID PLAN {row['peer']} {d} {p}:{rest}", file=sys.stderr)


def med(xs):
    return statistics.median(xs) if xs else None


def fmt(x):
    return "-" if x is None else (f"{x:.2f}" if isinstance(x, float) else str(x))


def table_rows(label, planners, results, problems_here):
    """Markdown rows for one domain (or the total) over `problems_here`."""
    solved = {pl: {k for k in problems_here if k in results[pl]} for pl in planners}
    common = set.intersection(*solved.values()) if planners else set()
    out = []
    for pl in planners:
        times = [results[pl][k][0] for k in common]
        costs = [results[pl][k][1] for k in common if results[pl][k][1] is not None]
        ratio = "-"
        if pl != YARDSTICK and YARDSTICK in results:
            both = [k for k in solved[pl] if k in results[YARDSTICK]]
            if both:
                ratio = f"{med([results[pl][k][0] for k in both]) / med([results[YARDSTICK][k][0] for k in both]):.2f}"
        out.append(f"| {label} | {pl} | {len(solved[pl])}/{len(problems_here)} | {len(common)} | {fmt(med(times))} | {fmt(med(costs))} | {ratio} |")
    return out


def summarize(rows):
    planners = sorted({r["peer"] for r in rows}, key=lambda x: (not x.startswith("bladec"), x))
    results = {pl: {} for pl in planners}  # planner -> (domain, problem) -> (wall, cost)
    keys = collections.defaultdict(set)
    for r in rows:
        keys[r["domain"]].add((r["domain"], r["problem"]))
        if r["solved"] == "1":
            results[r["peer"]][(r["domain"], r["problem"])] = (float(r["wall_seconds"]), r.get("cost"))
    print(f"| domain | planner | solved | commonly solved | median time there (s) | median cost there | median time / {YARDSTICK}'s (both solved) |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for d in sorted(keys):
        print("\n".join(table_rows(d, planners, results, keys[d])))
    print()
    print(f"| total | planner | solved | commonly solved | median time there (s) | median cost there | median time / {YARDSTICK}'s (both solved) |")
    print("|---|---|---:|---:|---:|---:|---:|")
    print("\n".join(table_rows("all", planners, results, set().union(*keys.values()))))
    found = collections.Counter((r["peer"], r["found_by"]) for r in rows if r["solved"] == "1" and r["found_by"])
    if found:
        print()
        print("plans found by component: " + ", ".join(f"{pl} {by} {n}" for (pl, by), n in sorted(found.items())))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bench")
    ap.add_argument("-t", type=int, default=60, help="seconds per problem, for every planner")
    ap.add_argument("-p", default="fd-lama-first,fd-ff,lapkt-bfws,pyperplan-gbf", help="peers.sh peers ('' for none)")
    ap.add_argument("-d", default="", help="comma-separated domain folders (default all)")
    ap.add_argument("--bladec", action="append", default=[], metavar="NAME=ARGS", help="a bladec configuration: its row name and `plan` arguments (default bladec= , the portfolio)")
    ap.add_argument("--reuse", help="a peers.sh output folder to read instead of running the peers")
    ap.add_argument("--reuse-bladec", action="store_true", help="summarize bladec's rows from the last run in --out instead of running it")
    ap.add_argument("--out", default=os.path.join(ROOT, "bench-results", "planner"))
    ap.add_argument("--no-build", action="store_true", help="use target/release/bladec as it is (no cargo build first)")
    a = ap.parse_args()
    domains = set(filter(None, a.d.split(",")))
    configs = [c.split("=", 1) for c in a.bladec] or [["bladec", ""]]
    if not a.no_build:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "bladec"], cwd=ROOT, check=True)
    os.makedirs(a.out, exist_ok=True)
    rows_file = os.path.join(a.out, "bladec.tsv")
    if a.reuse_bladec:
        with open(rows_file) as f:
            rows = [dict(zip(FIELDS, line.rstrip("\n").split("\t"))) for line in f]
    else:
        rows = []
        for name, args in configs:
            rows += run_bladec(name, shlex.split(args), a.bench, domains, a.t, a.out)
        with open(rows_file + ".tmp", "w") as f:
            f.writelines("\t".join(r[k] for k in FIELDS) + "\n" for r in rows)
        os.replace(rows_file + ".tmp", rows_file)
    plan_roots = {r["peer"]: os.path.join(a.out, "plans") for r in rows}
    peer_dir = a.reuse
    if not peer_dir and a.p:
        peer_dir = os.path.join(a.out, "peers")
        cmd = ["bash", os.path.join(SHARED, "peers.sh"), "-t", str(a.t), "-p", a.p, "-s", "all", "-o", peer_dir]
        if domains:
            cmd += ["-d", ",".join(sorted(domains))]
        subprocess.run([*cmd, a.bench], check=False, stdout=subprocess.DEVNULL)
    if peer_dir and os.path.exists(os.path.join(peer_dir, "results.tsv")):
        peers = read_peer_rows(peer_dir)
        if domains:
            peers = [r for r in peers if r["domain"] in domains]
        rows += peers
        plan_roots.update({r["peer"]: os.path.join(peer_dir, "plans") for r in peers})
    validate_all(a.bench, rows, plan_roots)
    load = open("/proc/loadavg").read().split()[0]
    print(f"time limit {a.t} s; load average at the end {load}; {os.cpu_count()} cores\n")
    summarize(rows)


if __name__ == "__main__":
    main()

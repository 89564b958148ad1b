"""Driver of bench/python.sh: prints the bindings' overhead tables."""

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

import bladec

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "calvin" / "domain.bpddl"


def best(f, runs):
    """Median and best wall time of `runs` calls of f."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def annotate_table(cli, demos, tmp, runs):
    d = bladec.Domain.load(DOMAIN)
    n = sum(1 for _ in open(demos))
    out = Path(tmp) / "cli.parquet"
    cli_t = best(lambda: subprocess.run([cli, "annotate", str(DOMAIN), demos, "-o", str(out)], check=True, capture_output=True), runs)
    table = bladec.annotate(d, [demos])
    assert table.num_rows == pq.read_metadata(out).num_rows
    py_t = best(lambda: bladec.annotate(d, [demos]), runs)
    py_pq = best(lambda: pq.write_table(bladec.annotate(d, [demos]), Path(tmp) / "py.parquet"), runs)
    print(f"### annotate, {n} demos, {table.num_rows} label rows (median / best of {runs})\n")
    print("| path | median s | best s | demos/s (best) | vs CLI (median) |")
    print("|---|---:|---:|---:|---:|")
    for name, (med, b) in [("`bladec annotate -o labels.parquet` (CLI, process start included)", cli_t), ("`bladec.annotate` -> pyarrow.Table", py_t), ("`bladec.annotate` + `pq.write_table`", py_pq)]:
        print(f"| {name} | {med:.2f} | {b:.2f} | {n / b:,.0f} | {med / cli_t[0]:.2f}x |")
    print()


class Passthrough:
    def __init__(self):
        self.calls = 0

    def perceive(self, obs):
        self.calls += 1
        return obs.atoms


class Empty:
    def __init__(self):
        self.calls = 0

    def perceive(self, obs):
        self.calls += 1
        return {}


def executor_overhead(episodes):
    d = bladec.Domain.load(DOMAIN)
    p = bladec.Problem.load(ROOT / "domains" / "calvin" / "problems" / "task6.bpddl", d)
    rust = bladec.Executor(d, p)
    calls = Passthrough()
    py = bladec.Executor(d, p, perception=calls)
    empty = Empty()
    py_empty = bladec.Executor(d, p, perception=empty)

    def many(e):
        return lambda: [e.run() for _ in range(episodes)]

    # Interleaved rounds: the machine's load varies.
    r, q, z = [], [], []
    for _ in range(5):
        r.append(best(many(rust), 1)[0])
        q.append(best(many(py), 1)[0])
        z.append(best(many(py_empty), 1)[0])
    per = calls.calls / 5
    print(f"### executor step through a Python perception (CALVIN task 6, symbolic environment, {episodes} episodes x 5 rounds, {per / episodes:.0f} perceptions per episode)\n")
    print("| perception | median s per round | per episode ms | overhead per perception µs |")
    print("|---|---:|---:|---:|")
    base = statistics.median(r)
    print(f"| runtime's pass-through (Rust) | {base:.3f} | {base / episodes * 1e3:.2f} | - |")
    for name, t in [("Python, returns `obs.atoms` (all 400+ atoms out and back)", q), ("Python, returns `{}` (call overhead alone)", z)]:
        m = statistics.median(t)
        print(f"| {name} | {m:.3f} | {m / episodes * 1e3:.2f} | {(m - base) / per * 1e6:.1f} |")
    print()


def ray_scaling(demos, tmp, workers):
    import ray

    import bladec.ray as br

    shards = br.shard([demos], Path(tmp) / "shards", 8)
    n = sum(1 for _ in open(demos))
    print(f"### Ray: {n} demos in 8 Parquet shards (a local cluster: k map worker processes and a CPU slot for the readers, on {os.cpu_count()} cores)\n")
    print("| workers | verify s | verify demos/s | annotate s | annotate demos/s |")
    print("|---:|---:|---:|---:|---:|")
    for k in workers:
        ray.init(num_cpus=k + 1, include_dashboard=False, log_to_driver=False, configure_logging=False)
        try:
            br.verify(DOMAIN, shards[:1], concurrency=k)  # start the actors' processes once
            t0 = time.perf_counter()
            br.verify(DOMAIN, shards, concurrency=k)
            tv = time.perf_counter() - t0
            t0 = time.perf_counter()
            br.annotate(DOMAIN, shards, Path(tmp) / f"labels-{k}", concurrency=k)
            ta = time.perf_counter() - t0
        finally:
            ray.shutdown()
        print(f"| {k} | {tv:.2f} | {n / tv:,.0f} | {ta:.2f} | {n / ta:,.0f} |")
    print()


def main():
    a = argparse.ArgumentParser()
    a.add_argument("--cli", required=True)
    a.add_argument("--demos", required=True)
    a.add_argument("--tmp", required=True)
    a.add_argument("--runs", type=int, default=5)
    a.add_argument("--episodes", type=int, default=200)
    a.add_argument("--workers", default="1,2")
    o = a.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.1f}\n")
    annotate_table(o.cli, o.demos, o.tmp, o.runs)
    executor_overhead(o.episodes)
    ray_scaling(o.demos, o.tmp, [int(k) for k in o.workers.split(",")])
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    sys.exit(main())

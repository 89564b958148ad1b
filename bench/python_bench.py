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


class Counted:
    """How many atoms the every-atom observation has."""

    def __init__(self):
        self.n = 0

    def perceive(self, obs):
        self.n = len(obs.atoms)
        return {}

    def count(self, executor):
        executor._time_perception(self, 1, every_atom=True)
        return range(self.n)


class Pairs:
    """Perception that answers with (atom, value, confidence) tuples it builds."""

    def perceive(self, obs):
        return [(a, v, 0.9) for a, v, _ in obs.readings]


def executor_overhead(episodes, calls):
    d = bladec.Domain.load(DOMAIN)
    p = bladec.Problem.load(ROOT / "domains" / "calvin" / "problems" / "task6.bpddl", d)
    rust = bladec.Executor(d, p)
    n_atoms = len(rust.symbolic_environment().observe().atoms)
    n_every = len(Counted().count(rust))
    # Per perception, exactly: the path an episode takes for one perception
    # (observation wrapped, GIL taken, answer read back), n calls in a row,
    # against the runtime's own pass-through on the same observation.
    timings = {name: [] for name in ("rust", "empty", "atoms", "pairs", "rust_every", "atoms_every")}
    for _ in range(5):  # interleaved rounds: the machine's load varies
        timings["rust"].append(rust._time_perception(None, calls))
        timings["empty"].append(rust._time_perception(Empty(), calls))
        timings["atoms"].append(rust._time_perception(Passthrough(), calls))
        timings["pairs"].append(rust._time_perception(Pairs(), calls))
        timings["rust_every"].append(rust._time_perception(None, calls, every_atom=True))
        timings["atoms_every"].append(rust._time_perception(Passthrough(), calls, every_atom=True))
    print(f"### one perception through Python (CALVIN task 6, {n_atoms} atoms observed; {calls} calls x 5 interleaved rounds, median)\n")
    print("| perception | µs per call | overhead vs Rust µs |")
    print("|---|---:|---:|")
    base = statistics.median(timings["rust"]) * 1e6
    print(f"| runtime's pass-through (Rust) | {base:.1f} | - |")
    for key, name in [
        ("empty", "Python, returns `{}` (the call alone)"),
        ("atoms", f"Python, returns `obs.atoms` (all {n_atoms} atoms out and back)"),
        ("pairs", f"Python, returns `[(a, v, 0.9) for a, v, _ in obs.readings]` ({n_atoms} tuples)"),
    ]:
        m = statistics.median(timings[key]) * 1e6
        print(f"| {name} | {m:.1f} | {m - base:.1f} |")
    every = statistics.median(timings["rust_every"]) * 1e6
    m = statistics.median(timings["atoms_every"]) * 1e6
    print(f"| runtime's pass-through (Rust), every ground atom ({n_every}) | {every:.1f} | - |")
    print(f"| Python, returns `obs.atoms` (every ground atom, {n_every}, out and back) | {m:.1f} | {m - every:.1f} |")
    print()

    calls_made = Passthrough()
    py = bladec.Executor(d, p, perception=calls_made)

    def many(e):
        return lambda: [e.run() for _ in range(episodes)]

    r, q = [], []
    for _ in range(5):
        r.append(best(many(rust), 1)[0])
        q.append(best(many(py), 1)[0])
    per = calls_made.calls / 5 / episodes
    print(f"### whole episodes (symbolic environment, {episodes} episodes x 5 rounds, {per:.0f} perceptions per episode)\n")
    print("| perception | per episode ms (median) |")
    print("|---|---:|")
    print(f"| runtime's pass-through (Rust) | {statistics.median(r) / episodes * 1e3:.2f} |")
    print(f"| Python, returns `obs.atoms` | {statistics.median(q) / episodes * 1e3:.2f} |")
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
    a.add_argument("--cli", help="the bladec binary (annotate)")
    a.add_argument("--demos", help="a JSONL demo corpus (annotate, ray)")
    a.add_argument("--tmp", help="a scratch folder (annotate, ray)")
    a.add_argument("--runs", type=int, default=5)
    a.add_argument("--episodes", type=int, default=200)
    a.add_argument("--workers", default="1,2")
    a.add_argument("--calls", type=int, default=2000)
    a.add_argument("--only", choices=["annotate", "executor", "ray"], help="run one section")
    o = a.parse_args()
    if o.only != "executor" and not (o.cli and o.demos and o.tmp):
        a.error("--cli, --demos and --tmp are needed unless --only executor")
    print(f"load average before: {os.getloadavg()[0]:.1f}\n")
    if o.only in (None, "annotate"):
        annotate_table(o.cli, o.demos, o.tmp, o.runs)
    if o.only in (None, "executor"):
        executor_overhead(o.episodes, o.calls)
    if o.only in (None, "ray"):
        ray_scaling(o.demos, o.tmp, [int(k) for k in o.workers.split(",")])
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    sys.exit(main())

"""Time the PDDL front ends of peer planners on the same (domain, problem)
pairs that `parse-check` reads: Fast Downward's translator parser,
pyperplan's parser, and unified-planning's PDDLReader. Each peer parses
every pair in one warm Python process (interpreter start-up excluded), so
the figures compare parsers, not process launches. Prints `peer seconds`
lines (median of --runs passes); a peer that is not installed prints NA.

usage: python parse_peers.py BENCH_DIR [--runs N]
"""
import glob
import os
import statistics
import sys
import time


def pairs(bench):
    out = []
    for d in sorted(glob.glob(os.path.join(bench, "*", "domain.pddl"))):
        folder = os.path.dirname(d)
        for p in sorted(glob.glob(os.path.join(folder, "*.pddl"))):
            if os.path.basename(p) != "domain.pddl":
                out.append((d, p))
    return out


def fd_parser():
    import up_fast_downward
    base = os.path.join(os.path.dirname(up_fast_downward.__file__), "downward", "builds", "release", "bin", "fast_downward", "translate")
    sys.path.insert(0, base)
    saved = sys.argv
    sys.argv = ["translate.py", "domain.pddl", "problem.pddl"]
    import pddl_parser  # noqa: E402  (the translator reads sys.argv at import)
    sys.argv = saved
    return lambda d, p: pddl_parser.open(domain_filename=d, problem_filename=p)


def pyperplan_parser():
    from pyperplan.pddl.parser import Parser

    def parse(d, p):
        parser = Parser(d, p)
        domain = parser.parse_domain()
        parser.parse_problem(domain)

    return parse


def up_parser():
    from unified_planning.io import PDDLReader
    import unified_planning.shortcuts  # noqa: F401

    reader = PDDLReader()
    return lambda d, p: PDDLReader().parse_problem(d, p)


def main():
    args = sys.argv[1:]
    runs = 3
    if "--runs" in args:
        i = args.index("--runs")
        runs = int(args[i + 1])
        del args[i : i + 2]
    work = pairs(args[0] if args else "../shared/benchmarks/ipc")
    for name, make in [("fast-downward", fd_parser), ("pyperplan", pyperplan_parser), ("unified-planning", up_parser)]:
        try:
            parse = make()
        except Exception as e:  # a peer that is not installed is reported, not fatal
            print(f"# {name} unavailable: {type(e).__name__}: {e}", file=sys.stderr)
            continue
        for d, p in work:
            dom = os.path.basename(os.path.dirname(d))
            try:
                times = []
                for _ in range(runs):
                    t = time.perf_counter()
                    parse(d, p)
                    times.append(time.perf_counter() - t)
                print(f"{name}\t{dom}\t{os.path.basename(p)}\t{statistics.median(times):.6f}", flush=True)
            except BaseException as e:  # noqa: BLE001  (parsers raise SystemExit too)
                print(f"{name}\t{dom}\t{os.path.basename(p)}\tNA\t{type(e).__name__}", flush=True)


if __name__ == "__main__":
    main()

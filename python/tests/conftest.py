"""Shared fixtures: the repository root (tests read the shipped domains and
demos), the CLI binary for comparisons, and the CALVIN domain."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import bladec

ROOT = Path(__file__).resolve().parents[2]
CALVIN = ROOT / "domains" / "calvin"


def find_cli():
    """The `bladec` binary: $BLADEC_BIN, else the workspace's target dirs."""
    if os.environ.get("BLADEC_BIN"):
        return Path(os.environ["BLADEC_BIN"])
    targets = [Path(os.environ["CARGO_TARGET_DIR"])] if os.environ.get("CARGO_TARGET_DIR") else []
    targets.append(ROOT / "target")
    for t in targets:
        for profile in ("release", "debug"):
            if (t / profile / "bladec").is_file():
                return t / profile / "bladec"
    found = shutil.which("bladec")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI; a missing binary fails the test (never skips it)."""
    exe = find_cli()
    if exe is None or not exe.is_file():
        pytest.fail("the bladec CLI is needed for comparisons: build it (cargo build -p bladec) or set BLADEC_BIN")

    def run(*args, check=True):
        r = subprocess.run([str(exe), *map(str, args)], cwd=ROOT, capture_output=True, text=True)
        if check and r.returncode not in (0, 1):
            raise AssertionError(f"bladec {' '.join(map(str, args))} exited {r.returncode}: {r.stderr}")
        return r

    return run


@pytest.fixture(scope="session")
def calvin():
    return bladec.Domain.load(CALVIN / "domain.bpddl")


@pytest.fixture(scope="session")
def task6(calvin):
    return bladec.Problem.load(CALVIN / "problems" / "task6.bpddl", calvin)


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    """Relative paths (as in the README) are taken from the repository root."""
    monkeypatch.chdir(ROOT)

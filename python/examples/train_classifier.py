"""Train BLADE state classifiers in PyTorch and run them in bladec.

Simulated CALVIN demos -> ``bladec.annotate`` (Algorithm 2's labels) ->
one small PointNet per predicate, trained on ``bladec.torch.cloud_datasets``
(the point clouds ``bladec train classifiers`` trains on) -> TorchScript ->
``artifacts.toml`` -> ``bladec check``, ``bladec score`` on the held-out
demos and ``bladec sim eval --artifacts`` on a task. Needs torch and a
``bladec`` built with ``--features torch`` (``--bladec PATH``, ``$BLADEC_BIN``,
else ``bladec`` on PATH). Run from the repository root:

    python python/examples/train_classifier.py --demos 40 --epochs 10 -o /tmp/py-learned

Prints held-out F1 per predicate (on the labelled frames of held-out demos,
and ``bladec score``'s against ground truth) and the task's success rate.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import torch
from torch import nn

import bladec
import bladec.sim
from bladec.torch import Classifier, CloudDataset, cloud_datasets, split_demos, write_artifacts

POINTS = 32
CHANNELS = 7  # x, y, z, r, g, b, valid (docs/learn.md)


class PointNet(nn.Module):
    """A PointNet over the 2k clouds of an atom's arguments (now and at
    the start): each point gets identity channels (which argument, whether
    from the start cloud), a shared MLP, max pooling per cloud (padding
    points zeroed) with a "seen" flag, then an MLP head to a probability.
    Input ``[B, 2k*32*7]``, output ``[B, 1]``: the manifest's shapes."""

    def __init__(self, arity: int, hidden: int = 32):
        super().__init__()
        self.clouds = 2 * arity
        self.points = POINTS
        self.channels = CHANNELS
        ident = torch.zeros(self.clouds, arity + 1)
        for c in range(self.clouds):
            ident[c, c % arity] = 1.0
            ident[c, arity] = float(c >= arity)
        self.register_buffer("ident", ident)
        self.point = nn.Sequential(nn.Linear(CHANNELS + arity + 1, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
        self.head = nn.Sequential(nn.Linear(self.clouds * (hidden + 1), hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b = x.shape[0]
        pts = x.reshape(b, self.clouds, self.points, self.channels)
        valid = pts[:, :, :, self.channels - 1 :]
        ident = self.ident.reshape(1, self.clouds, 1, -1).expand(b, self.clouds, self.points, self.ident.shape[1])
        h = self.point(torch.cat([pts, ident], dim=3)) * valid
        pooled = h.max(dim=2).values
        seen = valid.max(dim=2).values
        return torch.sigmoid(self.head(torch.cat([pooled, seen], dim=2).reshape(b, -1)))


def train(ds: CloudDataset, *, epochs: int, seed: int, per_epoch: int = 4096, batch: int = 128, lr: float = 2e-3) -> PointNet:
    """Class-weighted binary cross-entropy (labels are lopsided), Adam,
    ``per_epoch`` examples drawn per epoch (a predicate with few frames
    still gets enough steps); the initial weights and the draws follow
    from ``seed``. The recipe of ``bladec train classifiers`` (docs/learn.md)."""
    torch.manual_seed(seed)
    model = PointNet(ds.arity)
    n, pos = len(ds), float(ds.targets.sum())
    w_pos, w_neg = n / (2 * max(pos, 1.0)), n / (2 * max(n - pos, 1.0))
    draws = torch.utils.data.RandomSampler(ds, replacement=True, num_samples=per_epoch, generator=torch.Generator().manual_seed(seed))
    loader = torch.utils.data.DataLoader(ds, batch_size=batch, sampler=draws)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    model.train()
    for _ in range(epochs):
        for x, y in loader:
            p = model(x).reshape(-1)
            weight = torch.where(y > 0.5, torch.full_like(y, w_pos), torch.full_like(y, w_neg))
            loss = nn.functional.binary_cross_entropy(p, y, weight=weight)
            opt.zero_grad()
            loss.backward()
            opt.step()
    model.eval()
    return model


def f1_scores(model: nn.Module, ds: CloudDataset, threshold: float = 0.5) -> Dict[str, float]:
    """Confusion counts, F1 of the positive class and balanced accuracy
    (chance: 0.5) of ``model`` on ``ds``."""
    with torch.no_grad():
        pred = model(ds.inputs).reshape(-1) >= threshold
    truth = ds.targets > 0.5
    tp, fp = int((pred & truth).sum()), int((pred & ~truth).sum())
    fn, tn = int((~pred & truth).sum()), int((~pred & ~truth).sum())
    f1 = 2 * tp / (2 * tp + fp + fn) if tp else 0.0
    tpr = tp / (tp + fn) if tp + fn else 0.0
    tnr = tn / (tn + fp) if tn + fp else 0.0
    return {"tp": tp, "fp": fp, "fn": fn, "tn": tn, "f1": f1, "balanced_accuracy": (tpr + tnr) / 2}


def find_bladec(given: Optional[str]) -> str:
    exe = given or os.environ.get("BLADEC_BIN") or shutil.which("bladec")
    if not exe:
        sys.exit("no bladec CLI: pass --bladec PATH (a build with --features torch) or set BLADEC_BIN")
    return exe


def cli(exe: str, *args: str) -> Dict[str, Any]:
    """Runs ``bladec ARGS --format json``; exit 1 (a report with failures)
    still carries the report."""
    r = subprocess.run([exe, *args, "--format", "json"], capture_output=True, text=True)
    if r.returncode not in (0, 1) or not r.stdout.strip():
        raise RuntimeError(f"bladec {' '.join(args)} exited {r.returncode}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def run(
    out: Path,
    *,
    n_demos: int = 40,
    seed: int = 1,
    epochs: int = 10,
    per_epoch: int = 4096,
    predicates: Optional[Sequence[str]] = None,
    task: int = 1,
    states: int = 2,
    seeds: int = 1,
    exe: Optional[str] = None,
    log: Any = print,
) -> Dict[str, Any]:
    """The whole path; returns what it printed as a dict (``models`` holds
    the trained modules, ``held_out`` the held-out demo ids)."""
    exe = find_bladec(exe)
    domain = bladec.Domain.load("domains/calvin/domain.bpddl")
    demos = out / "demos"
    for _ in bladec.sim.demos(n_demos, seed=seed, out=demos):
        pass
    labels = bladec.annotate(domain, [demos])
    ids = sorted(set(labels.column("demo").to_pylist()))
    train_ids, test_ids = split_demos(ids, seed=seed)
    log(f"{len(ids)} demos, {labels.num_rows} label rows; {len(train_ids)} for training, {len(test_ids)} held out")
    train_sets = cloud_datasets(domain, demos, labels, demo_ids=train_ids)
    test_sets = cloud_datasets(domain, demos, labels, demo_ids=test_ids)
    (out / "models").mkdir(parents=True, exist_ok=True)
    bound: List[Classifier] = []
    models: Dict[str, nn.Module] = {}
    held: Dict[str, Dict[str, float]] = {}
    for name, ds in sorted(train_sets.items()):
        if predicates is not None and name not in predicates:
            continue
        if ds.positives == 0 or ds.negatives == 0:
            log(f"  {name}: labels of one value only ({ds.positives} true, {ds.negatives} false); left to the sensors")
            continue
        model = train(ds, epochs=epochs, seed=seed, per_epoch=per_epoch)
        file = f"models/{name}.pt"
        with warnings.catch_warnings():
            # TorchScript is what the runtime's libtorch loads, deprecated or not.
            warnings.filterwarnings("ignore", category=FutureWarning)
            torch.jit.script(model).save(str(out / file))
        bound.append(Classifier(name, file, 0.5, ds.scope, ds.distinct))
        models[file] = model
        test = test_sets.get(name)
        if test is not None and len(test):
            held[name] = f1_scores(model, test)
            s = held[name]
            log(f"  {name}: {len(ds)} training frames; held-out labelled frames {len(test)}: F1 {s['f1']:.3f}, balanced accuracy {s['balanced_accuracy']:.3f}")
    manifest = out / "artifacts.toml"
    write_artifacts(manifest, domain, bound)
    check = subprocess.run([exe, "check", str(manifest)], capture_output=True, text=True)
    if check.returncode != 0:
        raise RuntimeError(f"bladec check {manifest}: {check.stderr.strip()}")
    log(check.stdout.strip())
    score = cli(exe, "score", "--artifacts", str(manifest), *[str(demos / f"{i}.json") for i in test_ids])
    for row in score["predicates"]:
        log(f"  bladec score {row['name']}: F1 {row['f1']:.3f} (tp {row['tp']}, fp {row['fp']}, fn {row['fn']}, tn {row['tn']})")
    log(f"held-out F1 against ground truth (bladec score): overall {score['overall']['f1']:.3f}")
    evaluation = cli(
        exe, "sim", "eval", "--scene", "calvin", "--tasks", str(task), "--states", str(states), "--seeds", str(seeds), "--artifacts", str(manifest), "--min-success", "0"
    )
    rows = evaluation.get("tasks", [])
    for t in rows:
        log(f"sim eval task {t.get('task')}: success {t.get('success_rate', t.get('success'))} over {t.get('episodes')} episodes")
    return {"manifest": manifest, "models": models, "held_out": test_ids, "held_out_f1": held, "score": score, "eval": evaluation, "demos": demos}


def main(argv: Optional[Sequence[str]] = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--out", type=Path, required=True, help="folder for demos, models and artifacts.toml")
    ap.add_argument("--demos", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--examples-per-epoch", type=int, default=4096)
    ap.add_argument("--predicates", nargs="*", help="train only these (default: every predicate with both labels)")
    ap.add_argument("--task", type=int, default=1, help="the CALVIN task for sim eval")
    ap.add_argument("--states", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--bladec", help="a bladec built with --features torch")
    a = ap.parse_args(argv)
    run(a.out, n_demos=a.demos, seed=a.seed, epochs=a.epochs, per_epoch=a.examples_per_epoch, predicates=a.predicates, task=a.task, states=a.states, seeds=a.seeds, exe=a.bladec)


if __name__ == "__main__":
    main()

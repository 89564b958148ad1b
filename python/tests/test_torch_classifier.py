"""The PyTorch path end to end, tiny: simulated demos -> annotate ->
``bladec.torch.cloud_datasets`` -> a PointNet trained in PyTorch (the
example's) -> TorchScript -> ``write_artifacts`` -> ``bladec check``,
``bladec score`` and ``bladec sim eval --artifacts`` (a CLI built with
``--features torch``).

torch is optional locally (the test skips with the reason); CI sets
``BLADEC_REQUIRE_TORCH=1`` and then a missing torch fails it.
"""

import importlib.util
import json
import os
import subprocess
import sys

import pytest

import bladec
from conftest import ROOT, find_cli

if os.environ.get("BLADEC_REQUIRE_TORCH") == "1":
    import torch  # noqa: F401  (a missing torch is an error in CI)
else:
    torch = pytest.importorskip("torch", reason="torch is not installed (pip install torch==2.15.0); CI requires it")

from bladec.torch import ArtifactsError, Classifier, check_artifacts, cloud_datasets, score, split_demos, write_artifacts

PREDICATE = "is-turned-on"


def example():
    spec = importlib.util.spec_from_file_location("train_classifier", ROOT / "python" / "examples" / "train_classifier.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["train_classifier"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def torch_cli():
    """The CLI, which must be a build with libtorch."""
    exe = find_cli()
    if exe is None or not exe.is_file():
        pytest.fail("the bladec CLI is needed: build it with `cargo build -p bladec --features torch` or set BLADEC_BIN")
    r = subprocess.run([str(exe), "score", "--artifacts", "missing.toml", "x"], capture_output=True, text=True)
    if "without libtorch" in r.stderr:
        pytest.fail(f"{exe} was built without libtorch: build it with `cargo build -p bladec --features torch`")
    return str(exe)


@pytest.fixture(scope="module")
def trained(tmp_path_factory, torch_cli):
    out = tmp_path_factory.mktemp("py-learned")
    os.chdir(ROOT)
    lines = []
    result = example().run(out, n_demos=10, seed=3, epochs=2, per_epoch=2048, predicates=[PREDICATE, "pushed-right"], task=1, states=1, seeds=1, exe=torch_cli, log=lines.append)
    result["log"] = lines
    return result


def test_the_python_model_beats_chance_on_held_out_demos(trained):
    # On the labelled frames of the held-out demos (labels are lopsided:
    # most frames of a light are labelled on).
    s = trained["held_out_f1"][PREDICATE]
    assert s["tp"] + s["fn"] > 0 and s["f1"] >= 0.6, s
    # Against ground truth on every perceived frame of the held-out demos
    # (bladec score), where both values occur: a constant answer scores 0.5.
    row = next(r for r in trained["score"]["predicates"] if r["name"] == PREDICATE)
    pos, neg = row["tp"] + row["fn"], row["tn"] + row["fp"]
    assert pos > 0 and neg > 0, row
    assert (row["tp"] / pos + row["tn"] / neg) / 2 >= 0.75, row


def test_the_manifest_passes_bladec_check(trained, torch_cli):
    r = subprocess.run([torch_cli, "check", str(trained["manifest"])], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "2 classifier(s)" in r.stdout
    assert sorted(check_artifacts(trained["manifest"], bladec.Domain.load("domains/calvin/domain.bpddl"))["classifiers"]) == sorted([PREDICATE, "pushed-right"])


def test_bladec_score_agrees_with_the_python_models(trained, torch_cli):
    """libtorch running the TorchScript files and PyTorch running the
    modules they were saved from give the same readings on every frame."""
    d = bladec.Domain.load("domains/calvin/domain.bpddl")
    held = [str(trained["demos"] / f"{i}.json") for i in trained["held_out"]]
    ours = score(trained["manifest"], d, held, trained["models"])
    assert ours == trained["score"]
    assert sum(r["tp"] + r["fp"] + r["fn"] + r["tn"] for r in ours["predicates"]) > 0
    # A model the caller does not give, or one that raises, is the caller's error, raised as it was.
    with pytest.raises(KeyError, match="no model given"):
        score(trained["manifest"], d, held, {})

    def broken(x):
        raise RuntimeError("the model broke")

    with pytest.raises(RuntimeError, match="the model broke"):
        score(trained["manifest"], d, held, {file: broken for file in trained["models"]})


def test_sim_eval_runs_episodes_with_the_python_models(trained):
    tasks = trained["eval"]["tasks"]
    assert [t["episodes"] for t in tasks] == [1], trained["eval"]
    assert any("sim eval task" in line for line in trained["log"])


def test_datasets_are_split_by_demo_and_loadable(trained):
    d = bladec.Domain.load("domains/calvin/domain.bpddl")
    labels = bladec.annotate(d, [trained["demos"]])
    # The split is bladec train's: by id, whatever order the ids come in.
    ids = sorted(set(labels.column("demo").to_pylist()))
    train, held = split_demos(list(reversed(ids)), seed=3)
    assert sorted(held) == sorted(trained["held_out"]) and held and train
    ds = cloud_datasets(d, trained["demos"], labels, demo_ids=train)[PREDICATE]
    assert len(ds) > 0 and set(ds.demo) <= set(train)
    assert ds.inputs.shape == (len(ds), 2 * 1 * 32 * 7)
    # The valid channel is 0 or 1 on every point; the targets are the labels.
    valid = ds.inputs.reshape(len(ds), 2, 32, 7)[:, :, :, 6]
    assert bool(((valid == 0) | (valid == 1)).all())
    assert int(ds.targets.sum()) == ds.positives and len(ds) == ds.positives + ds.negatives
    x, y = next(iter(torch.utils.data.DataLoader(ds, batch_size=4)))
    assert x.shape == (4, 448) and y.dtype == torch.float32


def test_an_invalid_manifest_is_refused_and_nothing_is_written(trained, tmp_path):
    d = bladec.Domain.load("domains/calvin/domain.bpddl")
    with pytest.raises(ArtifactsError) as e:
        write_artifacts(tmp_path / "artifacts.toml", d, [Classifier(PREDICATE, "models/missing.pt")])
    assert e.value.line > 0 and "missing.pt" in str(e.value)
    assert not (tmp_path / "artifacts.toml").exists()
    with pytest.raises(ValueError, match="no predicate `no-such`"):
        write_artifacts(tmp_path / "artifacts.toml", d, [Classifier("no-such", "m.pt")])

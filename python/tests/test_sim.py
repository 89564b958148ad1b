"""The simulator from Python: an episode, a Python perception in the loop,
and demos identical to `bladec sim demos`."""

import pytest

import bladec
import bladec.sim


def test_episode_in_the_simulator():
    report = bladec.sim.run("calvin", 1, seed=7)
    assert report.success and report.stop == "goal" and report.physics_steps > 0
    assert report.trace["segments"] and report.trace["outcome"]["stop"] == "goal"


def test_python_perception_in_the_simulator():
    seen = []

    class Truth:
        def perceive(self, obs):
            seen.append(obs.frame)
            assert obs.features, "the simulator's observations carry features"
            return obs.atoms

    report = bladec.sim.run("calvin", 1, seed=7, perception=Truth())
    assert report.success and len(seen) >= 2
    assert report.trace["segments"] == bladec.sim.run("calvin", 1, seed=7).trace["segments"]

    class Raises:
        def perceive(self, obs):
            raise KeyError("camera")

    with pytest.raises(bladec.ExecutorError, match="camera") as e:
        bladec.sim.run("calvin", 1, perception=Raises())
    assert isinstance(e.value.__cause__, KeyError)


def test_demos_are_the_cli_demos(cli, tmp_path):
    ours = tmp_path / "py"
    made = list(bladec.sim.demos(2, seed=5, out=ours))
    assert len(made) == 2 and made[0]["trace"]["segments"]
    cli("sim", "demos", "--n", "2", "--seed", "5", "-o", tmp_path / "cli")
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(p.name for p in ours.iterdir())
    for n in names:
        assert (ours / n).read_bytes() == (tmp_path / "cli" / n).read_bytes(), n


def test_bad_scene_and_task():
    with pytest.raises(FileNotFoundError, match="scenes under domains/: .*calvin"):
        bladec.sim.Scene("nowhere")
    with pytest.raises(FileNotFoundError, match="task 99"):
        bladec.sim.run("calvin", 99)
    with pytest.raises(ValueError, match="probability"):
        bladec.sim.run("calvin", 1, noise=2)


def test_frame_samples_join_labels_and_features(calvin, tmp_path):
    import bladec.torch as bt

    made = list(bladec.sim.demos(2, seed=2, out=tmp_path))
    labels = bladec.annotate(calvin, [tmp_path / f"{d['id']}.json" for d in made])
    xs, ys, where = bt.frame_samples(labels, tmp_path, "is-open")
    assert xs and len(xs) == len(ys) == len(where)
    assert all(len(x) == bt.GRIPPER + bt.PER_OBJECT for x in xs)
    demo, atom, t = where[0]
    frame = [d for d in made if d["id"] == demo][0]["features"][t]
    assert xs[0] == bt.features_of(frame, atom.strip("()").split()[1:])
    assert set(ys) <= {0.0, 1.0}
    (tmp_path / f"{made[0]['id']}.features.jsonl").unlink()
    with pytest.raises(FileNotFoundError, match="no per-frame features"):
        bt.frame_samples(labels, tmp_path, "is-open")

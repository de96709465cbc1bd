"""Ray: sharded solve and batch on a local Ray cluster (``ray.init(num_cpus=2)``,
started by the test) give the single-process results.

Marked ``ray``; skipped when Ray is not installed unless
GRASPSYNTH_REQUIRE_RAY=1 (scripts/test.sh and .ci/run set it: there a
missing Ray is a failure)."""

import json
import os
from pathlib import Path

import pytest

if os.environ.get("GRASPSYNTH_REQUIRE_RAY") == "1":
    import ray
else:
    ray = pytest.importorskip("ray")
import graspsynth  # noqa: E402

pytestmark = pytest.mark.ray
ROOT = Path(__file__).resolve().parents[2]
VOLATILE = ("timings_s", "search", "shard", "merged")


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def strip(t):
    return {k: v for k, v in json.loads(t.to_json()).items() if k not in VOLATILE}


def test_solve_sharded_equals_single_process(cluster):
    import graspsynth.ray as gr

    task = graspsynth.Task.load(ROOT / "tasks" / "small_sphere.toml")
    single = graspsynth.solve(task, top=3, threads=1)
    for n in (2, 3):
        merged = gr.solve_sharded(task, shards=n, top=3)
        assert merged.merged == {"shards": n}
        # Every key but wall times, counters and provenance: bit for bit.
        assert strip(merged) == strip(single)
        assert merged.counts == single.counts
    with pytest.raises(graspsynth.GraspsynthError, match="shards must be >= 1"):
        gr.solve_sharded(task, shards=0)


def test_solve_sharded_reports_a_shard_error(cluster, tmp_path):
    import graspsynth.ray as gr

    # The shards fail in the workers (the task file was edited after it was
    # loaded): the driver gets the CLI library's message as a GraspsynthError.
    small = ROOT / "tasks" / "small_sphere.toml"
    copy = tmp_path / "copy.toml"
    copy.write_text(small.read_text().replace("../", str(ROOT) + "/"))
    task = graspsynth.Task.load(copy)
    copy.write_text(copy.read_text() + "\n")
    with pytest.raises(graspsynth.GraspsynthError) as local:
        graspsynth.solve(task, top=3, shard=(0, 2))
    with pytest.raises(graspsynth.GraspsynthError) as remote:
        gr.solve_sharded(task, shards=2, top=3)
    assert "changed since it was loaded" in str(local.value)
    assert str(remote.value) == str(local.value)


def test_batch_on_ray_equals_batch(cluster, tmp_path):
    import graspsynth.ray as gr

    m = ROOT / "tasks" / "batch_example.toml"
    a = gr.batch(m, out=tmp_path / "ray")
    b = graspsynth.batch(m, out=tmp_path / "local", threads=1)
    key = lambda ix: [(p["pair"], p["status"], p["best_rho"], p["grasps"], p["searched"]) for p in ix["pairs"]]
    assert key(a) == key(b) and a["complete"]
    on_disk = json.loads((tmp_path / "ray" / "index.json").read_text())
    assert key(on_disk) == key(a)
    for p in a["pairs"]:
        ta = json.loads((tmp_path / "ray" / p["table"]).read_text())
        tb = json.loads((tmp_path / "local" / p["table"]).read_text())
        assert ta["grasps"] == tb["grasps"]
    # Resumable as `graspsynth batch`: a rerun reuses the finished pairs.
    again = gr.batch(m, out=tmp_path / "ray")
    assert [p["status"] for p in again["pairs"]] == ["reused", "reused"]

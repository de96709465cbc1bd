"""pytest: the Python bindings against the CLI's tables and reports of the
same tasks (the CLI binary, target/release/graspsynth or $GRASPSYNTH_CLI,
run by the tests)."""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import graspsynth

ROOT = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("GRASPSYNTH_CLI", ROOT / "target" / "release" / "graspsynth"))
SMALL = ROOT / "tasks" / "small_sphere.toml"
CASE1 = ROOT / "tasks" / "paper_case1.toml"

# Keys that differ between two runs of one task: wall times, and the
# provenance of a shard / merge.
VOLATILE = ("timings_s", "shard", "merged")


def cli(*args, check=True):
    assert CLI.exists(), f"{CLI}: build the CLI first (cargo build --release -p graspsynth)"
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, check=check)


def cli_table(task, out, *args):
    cli("solve", task, "--quiet", "--out", out, *args)
    return json.loads((Path(out) / "table.json").read_text())


def strip(d):
    return {k: v for k, v in d.items() if k not in VOLATILE}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli")
    return graspsynth.Task.load(SMALL), cli_table(SMALL, out, "--top", "3", "--threads", "2"), out


def test_solve_matches_the_cli_table(small, tmp_path):
    task, c, _ = small
    t = graspsynth.solve(task, top=3, threads=2, out=tmp_path)
    assert task.name == "small_sphere" and task.mode == "spatial"
    assert len(t.grasps) == len(c["grasps"]) == 3
    nq = len(c["joints"])
    for g, cg in zip(t.grasps, c["grasps"]):
        assert g.rho == cg["rho"] and g.rank == cg["rank"] and g.tips == cg["tips"]
        assert isinstance(g.base, np.ndarray) and g.base.shape == (6,)
        assert np.array_equal(g.base, np.array(cg["base"]))
        assert g.worst_torque.shape == (nq,)
        assert np.array_equal(g.worst_torque, np.array(cg["worst_torque"]))
        # rho is the largest torque of the grasp over every joint (to the solver's tolerance).
        assert g.rho == pytest.approx(g.worst_torque.max(), rel=1e-6)
        assert g.q.shape == (len(cg["poses"]), nq)
        for p, cp in zip(g.poses, cg["poses"]):
            assert np.array_equal(p.q, np.array(cp["q"]))
            assert np.array_equal(p.object, np.array(cp["object"]))
            assert p.points_w.shape == (len(cp["contacts"]), 3)
            assert p.links == [k["link"] for k in cp["contacts"]]
            for k, ck in zip(p.contacts, cp["contacts"]):
                assert (k.finger, k.link, k.kind, k.index) == (ck["finger"], ck["link"], ck["kind"], ck["index"])
                for a in ("p_w", "n_w", "p_o", "p_l"):
                    assert np.array_equal(getattr(k, a), np.array(ck[a]))
                assert abs(np.linalg.norm(k.n_w) - 1.0) < 1e-9
        assert np.array_equal(g.binding.r_dd, np.array(cg["binding"]["r_dd"]))
    # The returned table and the file it wrote are the CLI's, wall times aside.
    on_disk = json.loads((tmp_path / "table.json").read_text())
    assert strip(on_disk) == strip(c)
    assert strip(json.loads(t.to_json())) == strip(c)
    assert (tmp_path / "table.csv").exists() and not (tmp_path / "partial.json").exists()
    assert t.fingerprint == c["fingerprint"] and t.counts == c["counts"] and t.search == c["search"]
    assert np.array_equal(t.rho, np.array([g["rho"] for g in c["grasps"]]))


def test_planar_paper_case_matches_the_cli(tmp_path):
    c = cli_table(CASE1, tmp_path / "cli", "--top", "2")
    t = graspsynth.solve(CASE1, top=2)
    assert t.mode == "planar" and t.method == "branch_and_bound"
    assert strip(json.loads(t.to_json())) == strip(c)
    assert t.grasps[0].base.shape == (3,)


def test_table_round_trips_through_table_json(small, tmp_path):
    _, _, out = small
    text = (out / "table.json").read_text()
    t = graspsynth.Table.load(out / "table.json")
    assert t.to_json() == text
    t.save(tmp_path)
    assert (tmp_path / "table.json").read_text() == text
    assert (tmp_path / "table.csv").read_text() == (out / "table.csv").read_text()
    assert graspsynth.Table.from_json(text).to_json() == text
    # Arrays edited in Python are what is written.
    t.grasps[0].poses[0].q[0] = 0.25
    assert json.loads(t.to_json())["grasps"][0]["poses"][0]["q"][0] == 0.25
    with pytest.raises(graspsynth.GraspsynthError, match="not a graspsynth table"):
        graspsynth.Table.from_json('{"format": "graspsynth.table/2"}')


def test_task_from_dict_equals_the_file(small, tmp_path):
    task, c, _ = small
    d = task.to_dict()
    assert d["name"] == "small_sphere" and d["contacts"]["mu"] == 0.5
    t = graspsynth.Task.from_dict(d, base_dir=SMALL.parent)
    # Paths of [hand] / [object] were made absolute against base_dir.
    assert Path(t.to_dict()["hand"]["urdf"]).is_absolute()
    table = graspsynth.solve(t, top=3, threads=2)
    assert json.loads(table.to_json())["grasps"] == c["grasps"]
    # The same dict, another friction coefficient: another table.
    d["contacts"]["mu"] = 0.3
    t2 = graspsynth.Task.from_dict(d, base_dir=SMALL.parent, path=tmp_path / "mu03.toml")
    assert t2.path == str(tmp_path / "mu03.toml") and t2.to_dict()["contacts"]["mu"] == 0.3
    with pytest.raises(graspsynth.GraspsynthError, match="TOML values"):
        graspsynth.Task.from_dict({"name": None})


def test_shards_and_merge_equal_the_unsharded_run(small):
    task, c, _ = small
    parts = [graspsynth.solve(task, top=3, threads=2, shard=(i, 3)) for i in range(3)]
    assert [p.shard["index"] for p in parts] == [0, 1, 2]
    assert sum(p.shard["searched"] for p in parts) == c["counts"]["searched"]
    m = graspsynth.merge(parts)
    assert m.merged == {"shards": 3} and m.shard is None
    assert strip(json.loads(m.to_json())) == {**strip(c), "search": m.search}
    assert json.loads(m.to_json())["grasps"] == c["grasps"]
    with pytest.raises(graspsynth.GraspsynthError, match="missing shard 2 of 3"):
        graspsynth.merge(parts[:2])
    with pytest.raises(graspsynth.GraspsynthError, match="given twice"):
        graspsynth.merge([parts[0], parts[0], parts[1], parts[2]])


def test_errors_carry_the_cli_messages(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.read_text().replace("mu = 0.5", "mu = -1.0"))
    for path in (bad, tmp_path / "missing.toml"):
        with pytest.raises(graspsynth.GraspsynthError) as e:
            graspsynth.Task.load(path)
        r = cli("solve", path, "--quiet", check=False)
        assert r.returncode == 1
        assert r.stderr.strip().splitlines()[-1] == f"error: {e.value}"
    # A bad shard: the CLI's --shard message.
    with pytest.raises(graspsynth.GraspsynthError) as e:
        graspsynth.solve(SMALL, shard="3/3")
    r = cli("solve", SMALL, "--quiet", "--shard", "3/3", check=False)
    assert r.stderr.strip().splitlines()[-1] == f"error: {e.value}"
    # A task file edited after loading is refused (its hash is the table's fingerprint).
    copy = tmp_path / "copy.toml"
    copy.write_text(SMALL.read_text().replace("../", str(SMALL.parent.parent) + "/"))
    t = graspsynth.Task.load(copy)
    copy.write_text(copy.read_text() + "\n")
    with pytest.raises(graspsynth.GraspsynthError, match="changed since it was loaded"):
        graspsynth.solve(t)
    with pytest.raises(TypeError, match="unexpected keyword argument 'threadz'"):
        graspsynth._native.check("", "", threadz=1)


def test_inspect_matches_the_cli():
    urdf = ROOT / "robots" / "tri_finger.urdf"
    r = graspsynth.inspect(urdf, q={"f1_yaw": 0.3, "f2_flex1": -0.2})
    c = json.loads(cli("inspect", urdf, "--q", "f1_yaw=0.3,f2_flex1=-0.2", "--json").stdout)
    n = len(c["joints"])
    assert r.joints == c["joints"] and r.q[c["joints"].index("f1_yaw")] == 0.3
    assert r.M_r.shape == (n, n) and np.array_equal(r.M_r, np.array(c["mass_matrix"]))
    assert np.allclose(r.M_r, r.M_r.T) and np.all(np.linalg.eigvalsh(r.M_r) > 0)
    assert r.g_r.shape == (n,) and np.array_equal(r.g_r, np.array(c["gravity_torque"]))
    for f in c["fingers"]:
        J = r.tip_jacobians[f["name"]]
        assert J.shape == (3, n) and np.array_equal(J, np.array(f["tip_jacobian"]))
        # Columns of other fingers' joints are zero.
        others = [i for i in range(n) if i not in f["q_indices"]]
        assert np.all(J[:, others] == 0.0)
    # Finite differences of the tip position against the Jacobian (a second method).
    f = c["fingers"][0]
    h = 1e-6
    for i in f["q_indices"]:
        name = c["joints"][i]
        qa = {"f1_yaw": 0.3, "f2_flex1": -0.2, name: r.q[i] + h}
        qb = {"f1_yaw": 0.3, "f2_flex1": -0.2, name: r.q[i] - h}
        pa = graspsynth.inspect(urdf, q=qa).tip_positions[f["name"]]
        pb = graspsynth.inspect(urdf, q=qb).tip_positions[f["name"]]
        assert np.allclose((pa - pb) / (2 * h), r.tip_jacobians[f["name"]][:, i], atol=1e-7)
    # Zero gravity: no gravity torque.
    assert np.all(graspsynth.inspect(urdf, gravity=(0, 0, 0)).g_r == 0.0)
    with pytest.raises(graspsynth.GraspsynthError, match="nope"):
        graspsynth.inspect(urdf, q={"nope": 1.0})


def test_check_matches_the_cli(tmp_path):
    c = graspsynth.check(SMALL, threads=2)
    r = cli("check", SMALL, "--out", tmp_path, "--threads", "2")
    # The CLI prints the report, then where pruned.csv went.
    assert r.stdout == c.report + f"wrote {tmp_path / 'pruned.csv'}\n"
    assert c.pruned_csv == (tmp_path / "pruned.csv").read_text()
    assert c.passing > 0 and c.why is None


def test_batch_matches_the_cli(tmp_path):
    m = ROOT / "tasks" / "batch_example.toml"
    ix = graspsynth.batch(m, out=tmp_path / "py", threads=2)
    cli("batch", m, "--out", tmp_path / "cli", "--threads", "2", "--quiet")
    c = json.loads((tmp_path / "cli" / "index.json").read_text())
    key = lambda ix: [(p["pair"], p["status"], p["best_rho"], p["grasps"], p["searched"]) for p in ix["pairs"]]
    assert key(ix) == key(c) and [p["status"] for p in ix["pairs"]] == ["solved", "solved"]
    for p in ix["pairs"]:
        a = json.loads((tmp_path / "py" / p["table"]).read_text())
        b = json.loads((tmp_path / "cli" / p["table"]).read_text())
        assert a["grasps"] == b["grasps"]
    # A rerun reuses the finished pairs.
    again = graspsynth.batch(m, out=tmp_path / "py", threads=2)
    assert [p["status"] for p in again["pairs"]] == ["reused", "reused"]


def test_the_gil_is_released_while_rust_works(small):
    task, _, _ = small
    done = threading.Event()
    err = []

    def work():
        try:
            graspsynth.solve(task, top=3, threads=1)
        except Exception as e:  # pragma: no cover - reported below
            err.append(e)
        finally:
            done.set()

    th = threading.Thread(target=work)
    ticks = 0
    th.start()
    # With the GIL held by the solve, this loop could not run until it ended.
    while not done.is_set():
        time.sleep(0.005)
        ticks += 1
    th.join()
    assert not err
    assert ticks >= 20


def test_ray_stays_optional():
    # The package works without importing Ray (only graspsynth.ray needs it).
    code = ("import sys, graspsynth; t = graspsynth.solve(sys.argv[1], top=1, threads=1); "
            "print(len(t.grasps), 'ray' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code, str(CASE1)], capture_output=True, text=True, check=True)
    assert r.stdout.split() == ["1", "False"]

"""Run graspsynth on a Ray cluster (optional extra: ``pip install .[ray]``).

:func:`solve_sharded` runs the n shards of a task as Ray tasks and merges
them (the same table as one :func:`graspsynth.solve`); :func:`batch` runs
the pairs of a batch manifest as Ray tasks and writes the index. Workers
must see the task's input files and the output directory at the same paths
(a shared file system, or a single machine). Call ``ray.init(...)`` first
(else Ray starts a local cluster)."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Union

import graspsynth
from graspsynth import GraspsynthError, Table, Task, _native

try:
    import ray as _ray
except ImportError as e:  # pragma: no cover - exercised only without ray
    raise ImportError("graspsynth.ray needs Ray: pip install 'graspsynth[ray]'") from e

__all__ = ["solve_sharded", "batch"]


def _get(refs: List[Any]) -> List[Any]:
    """``ray.get``; a task's GraspsynthError is raised as itself (the CLI's
    message), not wrapped in Ray's RayTaskError."""
    try:
        return _ray.get(refs)
    except _ray.exceptions.RayTaskError as e:
        cause = getattr(e, "cause", None)
        if isinstance(cause, GraspsynthError):
            raise GraspsynthError(str(cause)) from None
        raise


@_ray.remote
def _solve_shard(text: str, path: str, options: str) -> str:
    return _native.solve(text, path, options)


@_ray.remote
def _batch_pair(manifest: str, i: int, out: Optional[str], threads: Optional[int], force: bool) -> str:
    return _native.batch_pair(manifest, i, out, threads, force)


def solve_sharded(
    task: Union[Task, str, "os.PathLike[str]"],
    shards: int,
    top: Optional[int] = 10,
    threads: Optional[int] = 1,
    *,
    bound: Optional[float] = None,
    num_cpus: Optional[float] = None,
) -> Table:
    """Solve ``task`` as ``shards`` Ray tasks (``solve(task, shard=(i,
    shards))`` each, ``threads`` worker threads per task) and merge them.
    ``num_cpus``: Ray CPUs per task (default ``threads``, at least 1)."""
    t = task if isinstance(task, Task) else Task.load(task)
    if shards < 1:
        raise graspsynth.GraspsynthError(f"shards must be >= 1, got {shards}")
    cpus = num_cpus if num_cpus is not None else max(1, threads or 1)
    refs = []
    for i in range(shards):
        opts = json.dumps({"top": top, "threads": threads, "shard": f"{i}/{shards}", "bound": bound})
        refs.append(_solve_shard.options(num_cpus=cpus).remote(t.text, t.path, opts))
    texts = _get(refs)
    merged = _native.merge([(f"shard {i}/{shards}", s) for i, s in enumerate(texts)])
    return Table(json.loads(merged))


def batch(
    manifest: Union[str, "os.PathLike[str]"],
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    threads: Optional[int] = 1,
    force: bool = False,
    num_cpus: Optional[float] = None,
) -> Dict[str, Any]:
    """Run every pair of a batch manifest as a Ray task, then write
    index.json / index.csv (as ``graspsynth batch``: failed pairs record
    their error, finished pairs are reused). Returns the index as a dict."""
    m = os.fspath(manifest)
    o = None if out is None else os.fspath(out)
    plan = json.loads(_native.batch_plan(m, o))
    cpus = num_cpus if num_cpus is not None else max(1, threads or 1)
    refs = [_batch_pair.options(num_cpus=cpus).remote(m, i, o, threads, force)
            for i in range(len(plan["pairs"]))]
    rows = [json.loads(r) for r in _get(refs)]
    return json.loads(_native.batch_index(m, json.dumps(rows), o))

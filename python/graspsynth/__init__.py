"""graspsynth: grasps certified best for a task (Watanabe & Yoshikawa's
required acceleration and equilibrium-force sets, minimax by branch and
bound), from Python.

The work is done by the Rust library (the same code as the ``graspsynth``
command line) with the GIL released; tables are the CLI's ``table.json``
(format ``graspsynth.table/1``, docs/table.md) exposed as Python objects with
numpy arrays. Errors are :class:`GraspsynthError` with the CLI's messages.

Example::

    import graspsynth
    task = graspsynth.Task.load("tasks/paper_case1.toml")
    table = graspsynth.solve(task, top=10)
    best = table.grasps[0]
    print(best.rho, best.base, best.poses[0].q)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import GraspsynthError

__all__ = [
    "GraspsynthError",
    "Task",
    "Table",
    "Grasp",
    "GraspPose",
    "Contact",
    "Binding",
    "solve",
    "check",
    "merge",
    "inspect",
    "batch",
]

__version__ = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]


class Task:
    """A validated task: its TOML text and the task file it is (the file
    locates the task's relative input files, names it in error messages
    and is hashed into the table's fingerprint, so it must keep this text).

    Make one with :meth:`Task.load` (a task file, docs/tasks.md) or
    :meth:`Task.from_dict` (the TOML's keys as a dict)."""

    def __init__(self, text: str, path: PathLike):
        #: The task file's TOML text.
        self.text: str = text
        #: Absolute path of the task file.
        self.path: str = os.fspath(Path(path).absolute())
        info = json.loads(_native.task_info(self.text, self.path))
        #: Task name (``name`` key, else the file's stem).
        self.name: str = info["name"]
        #: ``"planar"`` or ``"spatial"``.
        self.mode: str = info["mode"]

    @classmethod
    def load(cls, path: PathLike) -> "Task":
        """Read and validate a task file (as ``graspsynth solve`` does; the
        same errors)."""
        p = os.fspath(Path(path).absolute())
        text, _ = _native.task_load(p)
        return cls(text, p)

    @classmethod
    def from_dict(cls, d: Dict[str, Any], base_dir: PathLike = ".",
                  path: Optional[PathLike] = None) -> "Task":
        """A task from a dict with the TOML's keys (e.g. :meth:`to_dict` of
        a task, edited). Relative paths of ``[hand]`` / ``[object]`` are
        relative to ``base_dir`` and written absolute. The task is written
        to ``path`` (default: a file under the temporary directory named by
        the task's name and a hash of its text), since a run hashes its task
        file into the table's fingerprint."""
        import hashlib
        import tempfile

        text = _native.task_text_from_json(json.dumps(d), os.fspath(Path(base_dir).absolute()))
        if path is None:
            d_tmp = Path(tempfile.gettempdir()) / "graspsynth_tasks"
            d_tmp.mkdir(parents=True, exist_ok=True)
            name = "".join(c if c.isalnum() or c in "-_" else "_" for c in str(d.get("name", "task")))
            p = d_tmp / f"{name}_{hashlib.sha256(text.encode()).hexdigest()[:16]}.toml"
        else:
            p = Path(path)
        if not p.exists() or p.read_text() != text:
            tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, p)
        return cls(text, p)

    def to_dict(self) -> Dict[str, Any]:
        """The task's keys as a dict (as written in the file; relative paths
        stay relative to the file's directory)."""
        return json.loads(_native.toml_to_json(self.text))

    def __repr__(self) -> str:
        return f"Task(name={self.name!r}, mode={self.mode!r}, path={self.path!r})"


def _arr(v: Any) -> np.ndarray:
    return np.asarray(v, dtype=np.float64)


def _lst(a: Any) -> Any:
    return a.tolist() if isinstance(a, np.ndarray) else a


def _rest(d: Dict[str, Any], known: Sequence[str]) -> Dict[str, Any]:
    return {k: v for k, v in d.items() if k not in known}


@dataclass
class Contact:
    """A contact of a grasp at one object pose."""

    finger: str
    link: str
    #: ``tip``, ``vertex`` or ``surface``.
    kind: str
    #: Contact candidate (tip) or outline vertex (vertex) index.
    index: Optional[int]
    #: Point in W (m), shape (3,).
    p_w: np.ndarray
    #: Unit normal in W into the object, shape (3,).
    n_w: np.ndarray
    #: Point in the object frame (m).
    p_o: np.ndarray
    #: Point in the link frame (m).
    p_l: np.ndarray
    #: Other keys of the table's contact (kept for the round trip).
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)

    _KEYS = ("finger", "link", "kind", "index", "p_w", "n_w", "p_o", "p_l")

    @classmethod
    def _from(cls, d: Dict[str, Any]) -> "Contact":
        return cls(d["finger"], d["link"], d["kind"], d.get("index"),
                   _arr(d["p_w"]), _arr(d["n_w"]), _arr(d["p_o"]), _arr(d["p_l"]), _rest(d, cls._KEYS))

    def _to(self) -> Dict[str, Any]:
        return {**self.extra, "finger": self.finger, "link": self.link, "kind": self.kind, "index": self.index,
                "p_w": _lst(self.p_w), "n_w": _lst(self.n_w), "p_o": _lst(self.p_o), "p_l": _lst(self.p_l)}


@dataclass
class GraspPose:
    """A grasp at one object pose of S_B (pose 0 = B_r)."""

    pose: int
    #: Object pose in W: planar [x, y, theta], spatial [x, y, z, roll, pitch, yaw].
    object: np.ndarray
    #: Joint coordinates (rad / m), in the order of :attr:`Table.joints`.
    q: np.ndarray
    contacts: List[Contact]
    #: Other keys of the table's pose (kept for the round trip).
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def _from(cls, d: Dict[str, Any]) -> "GraspPose":
        return cls(d["pose"], _arr(d["object"]), _arr(d["q"]), [Contact._from(c) for c in d["contacts"]],
                   _rest(d, ("pose", "object", "q", "contacts")))

    def _to(self) -> Dict[str, Any]:
        return {**self.extra, "pose": self.pose, "object": _lst(self.object), "q": _lst(self.q),
                "contacts": [c._to() for c in self.contacts]}

    @property
    def points_w(self) -> np.ndarray:
        """The contact points in W (m), shape (n_contacts, 3)."""
        return np.array([c.p_w for c in self.contacts], dtype=np.float64).reshape(-1, 3)

    @property
    def normals_w(self) -> np.ndarray:
        """The unit contact normals in W (into the object), shape (n_contacts, 3)."""
        return np.array([c.n_w for c in self.contacts], dtype=np.float64).reshape(-1, 3)

    @property
    def links(self) -> List[str]:
        """The link of each contact."""
        return [c.link for c in self.contacts]


@dataclass
class Binding:
    """Where rho is attained: pose, acceleration vertex, force vertex."""

    pose: int
    acc: int
    force: int
    #: The acceleration vertex (m/s^2, rad/s^2).
    r_dd: np.ndarray
    #: The force vertex (N, N m).
    w_d: np.ndarray
    #: Other keys of the table's binding (kept for the round trip).
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass
class Grasp:
    """One grasp of a table."""

    rank: int
    #: Worst-case peak joint torque (N m).
    rho: float
    base_index: int
    #: Palm pose in W (planar [x, y, theta], spatial [x, y, z, roll, pitch, yaw]).
    base: np.ndarray
    tips: List[int]
    branches: List[int]
    contacts_per_finger: List[int]
    enveloping: bool
    binding: Binding
    #: Per joint, the largest |tau_k| over every pose and vertex pair (N m).
    worst_torque: np.ndarray
    #: The grasp at every object pose of S_B (pose 0 = B_r).
    poses: List[GraspPose]
    #: Searched candidates that are this same grasp (other IK branches; 1 when rows are candidates).
    same_grasp: int = 1
    #: Spatial: how the palm pose was made (approach direction, stand-off, roll).
    approach: Optional[Dict[str, Any]] = None
    #: Other keys of the table's grasp (``sub2_values`` of ``solve(detail=True)``; kept for the round trip).
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)

    _KEYS = ("rank", "rho", "base_index", "base", "tips", "branches", "contacts_per_finger", "enveloping",
             "binding", "worst_torque", "poses", "same_grasp", "approach")

    @classmethod
    def _from(cls, d: Dict[str, Any]) -> "Grasp":
        b = d["binding"]
        return cls(
            d["rank"], d["rho"], d["base_index"], _arr(d["base"]), list(d["tips"]), list(d["branches"]),
            list(d["contacts_per_finger"]), d["enveloping"],
            Binding(b["pose"], b["acc"], b["force"], _arr(b["r_dd"]), _arr(b["w_d"]),
                    _rest(b, ("pose", "acc", "force", "r_dd", "w_d"))),
            _arr(d["worst_torque"]), [GraspPose._from(p) for p in d["poses"]], d.get("same_grasp", 1),
            d.get("approach"), _rest(d, cls._KEYS),
        )

    @property
    def q(self) -> np.ndarray:
        """Joint coordinates at every pose (rad / m), shape (n_poses, n_joints)."""
        return np.array([p.q for p in self.poses], dtype=np.float64)

    def __getattr__(self, key: str) -> Any:
        try:
            return self.__dict__["extra"][key]
        except KeyError:
            raise AttributeError(key) from None

    def _to(self) -> Dict[str, Any]:
        b = self.binding
        d = {
            **self.extra,
            "rank": self.rank, "rho": self.rho, "base_index": self.base_index, "base": _lst(self.base),
            "tips": self.tips, "branches": self.branches, "contacts_per_finger": self.contacts_per_finger,
            "enveloping": self.enveloping,
            "binding": {**b.extra, "pose": b.pose, "acc": b.acc, "force": b.force, "r_dd": _lst(b.r_dd), "w_d": _lst(b.w_d)},
            "worst_torque": _lst(self.worst_torque), "same_grasp": self.same_grasp,
            "poses": [p._to() for p in self.poses],
        }
        if self.approach is not None:
            d["approach"] = self.approach
        return d


class Table:
    """A grasp table (``table.json``, docs/table.md): :attr:`grasps`, best
    first, as :class:`Grasp` objects, and every other key of the file as an
    attribute of the same name (``format``, ``tool``, ``task``,
    ``task_path``, ``fingerprint``, ``inputs``, ``warnings``, ``task_name``,
    ``mode``, ``method``, ``top_k``, ``joints``, ``fingers``, ``counts``,
    ``pruned``, ``search``, ``timings_s``, ``generation``, ``object``,
    ``mu``, ``vertices``, ``conventions``, ``bound``, ``shard``,
    ``merged``; the optional ones are ``None`` when absent)."""

    #: Keys a table may lack (``None`` then).
    _OPTIONAL = ("generation", "bound", "shard", "merged")

    def __init__(self, doc: Dict[str, Any]):
        self._doc = {k: v for k, v in doc.items() if k != "grasps"}
        #: The grasps, best first.
        self.grasps: List[Grasp] = [Grasp._from(g) for g in doc["grasps"]]

    def __getattr__(self, key: str) -> Any:
        try:
            return self.__dict__["_doc"][key]
        except KeyError:
            if key in Table._OPTIONAL:
                return None
            raise AttributeError(key) from None

    @property
    def rho(self) -> np.ndarray:
        """rho of every grasp, best first (N m), shape (n_grasps,)."""
        return np.array([g.rho for g in self.grasps], dtype=np.float64)

    @classmethod
    def from_json(cls, text: str) -> "Table":
        """A table from table.json's text (checked by the Rust reader)."""
        return cls(json.loads(_native.table_text(text)))

    @classmethod
    def load(cls, path: PathLike) -> "Table":
        """Read a table.json."""
        return cls(json.loads(_native.read_table(os.fspath(path))))

    def to_dict(self) -> Dict[str, Any]:
        """The table as table.json's dict."""
        d = dict(self._doc)
        d["grasps"] = [g._to() for g in self.grasps]
        return d

    def to_json(self) -> str:
        """table.json's text, exactly as the CLI writes it."""
        return _native.table_text(json.dumps(self.to_dict()))

    def save(self, dir: PathLike) -> None:
        """Write ``dir/table.json`` and ``dir/table.csv`` (atomically)."""
        _native.write_table(json.dumps(self.to_dict()), os.fspath(dir))

    def __len__(self) -> int:
        return len(self.grasps)

    def __repr__(self) -> str:
        best = f", best rho {self.grasps[0].rho:.6g} N m" if self.grasps else ""
        return f"Table(task={self.task_name!r}, {len(self.grasps)} grasps{best})"


ShardSpec = Union[None, str, Tuple[int, int]]


def _shard_text(shard: ShardSpec) -> Optional[str]:
    if shard is None:
        return None
    if isinstance(shard, str):
        return shard
    i, n = shard
    return f"{int(i)}/{int(n)}"


def _task(task: Union[Task, PathLike]) -> Task:
    return task if isinstance(task, Task) else Task.load(task)


def solve(
    task: Union[Task, PathLike],
    top: Optional[int] = 10,
    threads: Optional[int] = None,
    shard: ShardSpec = None,
    *,
    bound: Optional[float] = None,
    out: Optional[PathLike] = None,
    progress: bool = False,
    exhaustive: bool = False,
    solver: Optional[str] = None,
    detail: bool = False,
) -> Table:
    """Solve a task (``graspsynth solve``): candidates, branch and bound, the
    table of the ``top`` best grasps (``None``: the task's ``search.top_k``).

    ``threads``: worker threads (``None``: the task's ``search.threads``; 0 =
    all cores). ``shard``: ``(i, n)``, ``"i/n"`` or ``"auto/n"`` to search
    one of n parts (0-based i; :func:`merge` the n tables). ``bound``: seed
    of the bound (N m; the table's ``bound["exact"]`` says whether it is
    certified). ``out``: also write table.json / table.csv there (default:
    nothing written). ``progress``: the CLI's progress display on stderr
    (off by default). ``exhaustive``: evaluate every candidate (no branch
    and bound). ``solver``: ``"reduced"`` or ``"clarabel"`` for Subproblem
    2 (default: the task's). ``detail``: every Subproblem 2 value of each
    grasp (``grasp.sub2_values``).

    The GIL is released while Rust works: other Python threads run, and
    :func:`solve` can be called from several threads at once."""
    t = _task(task)
    opts = {"top": top, "threads": threads, "shard": _shard_text(shard), "bound": bound,
            "out": None if out is None else os.fspath(out), "progress": progress,
            "exhaustive": exhaustive, "solver": solver, "detail": detail}
    return Table(json.loads(_native.solve(t.text, t.path, json.dumps(opts))))


@dataclass
class CheckReport:
    """What ``graspsynth check`` found: the printed report (counts per
    pruning reason and pose), pruned.csv's text, how many candidates pass
    every check, and why none does (``None`` when some do)."""

    report: str
    pruned_csv: str
    passing: int
    why: Optional[str]


def check(task: Union[Task, PathLike], threads: Optional[int] = None,
          progress: bool = False) -> CheckReport:
    """Generate and prune the candidates without solving (``graspsynth
    check``)."""
    t = _task(task)
    d = json.loads(_native.check(t.text, t.path, threads, progress))
    return CheckReport(d["report"], d["pruned_csv"], d["passing"], d["why"])


def merge(tables: Sequence[Union[Table, PathLike]]) -> Table:
    """Merge the tables of the n shards of one task (``graspsynth merge``):
    the unsharded run's table. Tables or paths of table.json files."""
    items = []
    for i, t in enumerate(tables):
        if isinstance(t, Table):
            items.append((f"table #{i}", json.dumps(t.to_dict())))
        else:
            p = os.fspath(t)
            items.append((p, _native.read_table(p)))
    return Table(json.loads(_native.merge(items)))


@dataclass
class HandReport:
    """``inspect``: a hand at one configuration (docs/inspect.md)."""

    #: Coordinate (joint) names, in the order of q and of the matrices' rows / columns.
    joints: List[str]
    #: The configuration used (rad or m), shape (nq,).
    q: np.ndarray
    #: M_r, the joint-space inertia matrix, shape (nq, nq) (kg m^2; kg on prismatic rows / columns).
    M_r: np.ndarray
    #: g_r, the joint torques holding the fingers against gravity, shape (nq,) (N m or N).
    g_r: np.ndarray
    #: Per finger name: the fingertip point's positional Jacobian in the palm frame, shape (3, nq) (m/rad or m/m).
    tip_jacobians: Dict[str, np.ndarray]
    #: Per finger name: the fingertip position (palm frame, m).
    tip_positions: Dict[str, np.ndarray]
    #: The whole report (docs/inspect.md).
    report: Dict[str, Any] = field(repr=False)


def inspect(
    urdf: PathLike,
    q: Optional[Dict[str, float]] = None,
    hand: Optional[PathLike] = None,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
    package_path: Sequence[PathLike] = (),
) -> HandReport:
    """A hand's M_r, g_r and fingertip Jacobians at ``q`` (joint name ->
    value; others 0 clamped into their limits), as ``graspsynth inspect``."""
    r = json.loads(_native.inspect(
        os.fspath(urdf), None if hand is None else os.fspath(hand),
        None if q is None else json.dumps(q), [float(g) for g in gravity],
        [os.fspath(p) for p in package_path]))
    return HandReport(
        joints=r["joints"], q=_arr(r["q"]), M_r=_arr(r["mass_matrix"]), g_r=_arr(r["gravity_torque"]),
        tip_jacobians={f["name"]: _arr(f["tip_jacobian"]) for f in r["fingers"]},
        tip_positions={f["name"]: _arr(f["tip_position"]) for f in r["fingers"]},
        report=r,
    )


def batch(
    manifest: PathLike,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: bool = False,
    force: bool = False,
) -> Dict[str, Any]:
    """Run a batch manifest in this process (``graspsynth batch``); returns
    index.json as a dict."""
    return json.loads(_native.batch(os.fspath(manifest), None if out is None else os.fspath(out),
                                    threads, progress, force))

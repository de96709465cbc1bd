"""Type stubs of the Rust module graspsynth._native: strings in, strings out
(task TOML text, table.json text, JSON reports). Use the package's API
(graspsynth.solve, Task, Table...) rather than these."""
from typing import List, Optional, Sequence, Tuple

__version__: str
#: The table format this build writes (``graspsynth.table/2``).
TABLE_FORMAT: str

class GraspsynthError(Exception):
    """An error of graspsynth with the CLI's message (what it prints after ``error: ``)."""

def task_load(path: str) -> Tuple[str, str]:
    """Read and validate a task file: its text and JSON ``{name, mode}``."""
def task_info(text: str, path: str) -> str:
    """Validate task text as the file at ``path`` (which must hold it): JSON ``{name, mode}``."""
def task_text_from_json(json: str, base_dir: str) -> str:
    """TOML text of a task given as JSON keys, paths made absolute against ``base_dir``."""
def toml_to_json(text: str) -> str:
    """The keys of TOML text as JSON."""
def solve(text: str, path: str, options: str) -> str:
    """``graspsynth solve``; ``options``: JSON ``{top, threads, shard, bound, out, progress,
    exhaustive, solver, detail}``. Returns table.json's text."""
def check(text: str, path: str, threads: Optional[int] = None, progress: bool = False) -> str:
    """``graspsynth check``: JSON ``{report, pruned_csv, passing, why}``."""
def merge(tables: List[Tuple[str, str]]) -> str:
    """``graspsynth merge`` of ``(name, table.json text)`` pairs: the merged table.json's text."""
def table_text(json: str) -> str:
    """A table's text exactly as the CLI writes it."""
def read_table(path: str) -> str:
    """Read a table.json (checked)."""
def write_table(json: str, dir: str) -> None:
    """Write table.json and table.csv into ``dir`` atomically."""
def inspect(urdf: str, hand: Optional[str] = None, q: Optional[str] = None,
            gravity: Sequence[float] = (0.0, 0.0, -9.81), package_path: Sequence[str] = ()) -> str:
    """``graspsynth inspect --json``; ``q``: JSON object joint name -> value."""
def batch_plan(manifest: str, out: Optional[str] = None) -> str:
    """A batch's plan: JSON ``{dir, name, pairs: [{pair, hand, object}]}``."""
def batch_pair(manifest: str, i: int, out: Optional[str] = None, threads: Optional[int] = None,
               force: bool = False) -> str:
    """Run pair ``i`` of a batch: the index row's JSON (a failure is the row's ``error``)."""
def batch_index(manifest: str, rows: str, out: Optional[str] = None) -> str:
    """Write index.json / index.csv from the rows (JSON list): index.json's text."""
def batch(manifest: str, out: Optional[str] = None, threads: Optional[int] = None,
          progress: bool = False, force: bool = False) -> str:
    """``graspsynth batch`` in this process: index.json's text."""

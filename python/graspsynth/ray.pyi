import os
from typing import Any, Dict, Optional, Union

from graspsynth import Table, Task

def solve_sharded(task: Union[Task, str, os.PathLike[str]], shards: int, top: Optional[int] = 10,
                  threads: Optional[int] = 1, *, bound: Optional[float] = None,
                  num_cpus: Optional[float] = None) -> Table: ...
def batch(manifest: Union[str, os.PathLike[str]], out: Optional[Union[str, os.PathLike[str]]] = None,
          threads: Optional[int] = 1, force: bool = False, num_cpus: Optional[float] = None) -> Dict[str, Any]: ...

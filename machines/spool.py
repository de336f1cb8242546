"""The spooler: place job folders into the laser's queue folder in order, one at a time.

Each job folder is copied to a hidden temporary folder inside the queue and renamed into place
(a rename within one file system is atomic), so the job software never sees a half-copied job.
After placing a job the spooler waits for the operator (``wait(prompt) -> bool``) before placing
the next: the panel has to be pushed through and re-aligned between segments. ``spool.json`` in
the queue records what was placed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Callable

from egg.contracts.document import load
from egg.errors import EggFileError
from egg.files import write_json

#: ``spool.json`` in the queue folder: what the spooler placed and what is pending
SCHEMA = "egg.spool/1"


def spool(folders: list[Path], queue: str | Path, wait: Callable[[str], bool] | None = None,
          progress=None) -> list[Path]:
    """Place ``folders`` into ``queue`` in order; returns the placed paths (fewer if the operator stopped)."""
    queue = Path(queue)
    queue.mkdir(parents=True, exist_ok=True)
    placed = []
    for k, folder in enumerate(folders):
        folder = Path(folder)
        target = queue / f"{k:03d}-{folder.name}"
        if target.exists():
            raise EggFileError(f"{target} is already in the queue; empty the queue folder or choose another --queue")
        tmp = queue / f".{target.name}.partial"
        if tmp.exists():
            shutil.rmtree(tmp)
        shutil.copytree(folder, tmp)
        os.replace(tmp, target)
        placed.append(target)
        write_json(queue / "spool.json", {"schema": SCHEMA, "placed": [p.name for p in placed],
                                          "pending": [Path(f).name for f in folders[k + 1:]]})
        if progress:
            progress("spool", k + 1, len(folders))
        if k + 1 < len(folders) and wait is not None:
            nxt = Path(folders[k + 1])
            steps = (nxt / "steps.txt").read_text() if (nxt / "steps.txt").is_file() else ""
            prompt = (f"Job {target.name} is in the queue: run it. When it has finished, prepare the next "
                      f"segment ({nxt.name}):\n{steps}")
            if not wait(prompt):
                break
    return placed


def placed(queue: str | Path) -> list[str]:
    """Names of the jobs the spooler placed in ``queue`` (from spool.json)."""
    path = Path(queue) / "spool.json"
    if not path.is_file():
        return []
    doc, _ = load(path, SCHEMA, "it is rewritten by the next `egg machine spool` into this queue")
    return [str(name) for name in doc.get("placed") or []]

"""The checkpoint directory of a run: its description and one file per finished chunk.

``DIR/run.json`` holds what defines the run (robot hash, grid, orientations, options, seed, chunking);
``DIR/chunk-000123.npz`` the result of chunk 123, written to a temporary name and renamed, so a file
that exists is whole. A run given the same directory skips the chunks found there; a directory of
another run is refused (nothing is mixed or counted twice).
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from .._errors import InvalidParameterError

_CHUNK = re.compile(r"^chunk-(\d{6,})\.npz$")


class Checkpoint:
    """A run's directory: ``done()`` lists finished chunks, ``write(i, arrays)``, ``read(i)``."""

    def __init__(self, path, run: dict):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        meta = self.path / "run.json"
        text = json.dumps(run, sort_keys=True, default=plain)
        if meta.exists():
            found = json.loads(meta.read_text())
            wanted = json.loads(text)
            if found != wanted:
                differ = sorted(k for k in set(found) | set(wanted) if found.get(k) != wanted.get(k))
                raise InvalidParameterError(
                    f"invalid checkpoint: {self.path} holds another run (it differs in {', '.join(differ)}); "
                    "give a new directory, or remove this one to start over"
                )
        else:
            _atomic_write(meta, text.encode())

    def _file(self, i: int) -> Path:
        return self.path / f"chunk-{i:06d}.npz"

    def done(self) -> set[int]:
        """Indices of the chunks whose results are on disk."""
        return {int(m.group(1)) for name in os.listdir(self.path) if (m := _CHUNK.match(name))}

    def write(self, i: int, arrays: dict) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=".chunk-", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)
            os.replace(tmp, self._file(i))
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def read(self, i: int) -> dict:
        with np.load(self._file(i)) as z:
            return {k: z[k] for k in z.files}


def plain(value):
    """A JSON form of what json cannot write itself: numpy scalars and arrays as numbers and lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} cannot be written to a run description")


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


__all__ = ["Checkpoint", "plain"]

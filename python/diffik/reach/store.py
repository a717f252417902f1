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
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .._errors import DiffikError, InvalidParameterError

_CHUNK = re.compile(r"^chunk-(\d+)\.npz$")

#: The largest ratio of an array's bytes to its compressed bytes that deflate reaches (about 1032), with a
#: margin: a member that claims more holds a size no data backs.
_DEFLATE_RATIO = 1100

#: What reading a damaged or foreign ``.npz`` raises, besides a DiffikError.
_READ_ERRORS = (OSError, EOFError, ValueError, KeyError, TypeError, IndexError, AttributeError, zlib.error)


def read_npz(path, what: str, keys=None) -> dict:
    """The arrays of the ``.npz`` file ``path`` (``what`` names it in messages: "map file", "checkpoint
    chunk"), read without pickles and without trusting the sizes it declares: each array's header must
    agree with the bytes stored for it before anything is allocated. ``keys``: the arrays that must be
    there. A damaged, truncated or foreign file raises InvalidParameterError naming the file and what is
    wrong."""

    def bad(reason: str) -> InvalidParameterError:
        return InvalidParameterError(f"invalid {what} {path}: {reason}")

    try:
        archive = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise bad("no such file") from None
    except IsADirectoryError:
        raise bad("it is a directory") from None
    except zipfile.BadZipFile:
        raise bad("not an .npz archive (damaged, truncated, or another kind of file)") from None
    except OSError as e:
        raise bad(f"cannot read it ({e.strerror or e})") from None
    out = {}
    try:
        with archive:
            names = {}
            for info in archive.infolist():
                if not info.filename.endswith(".npy"):
                    raise bad(f"it holds '{info.filename[:80]}', which is not an array; it was not written by diffik")
                names[info.filename[:-4]] = info
            missing = [k for k in (keys or ()) if k not in names]
            if missing:
                raise bad(f"it lacks {', '.join(missing)}; it was not written by this version of diffik, or is damaged")
            for key, info in names.items():
                with archive.open(info) as f:
                    version = np.lib.format.read_magic(f)
                    if version == (1, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                    elif version == (2, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
                    else:
                        raise bad(f"array '{key}' has an unknown format version {version}")
                    if dtype.hasobject:
                        raise bad(f"array '{key}' holds Python objects; a diffik file holds numbers only")
                    count = int(np.prod(shape, dtype=object))
                    claimed = count * dtype.itemsize
                    room = info.file_size - f.tell()
                    if claimed > room or info.file_size > _DEFLATE_RATIO * info.compress_size + 4096:
                        raise bad(
                            f"array '{key}' claims {claimed} bytes (shape {tuple(shape)}) but {max(room, 0)} are "
                            "stored; the file is damaged or forged"
                        )
                with archive.open(info) as f:
                    out[key] = np.lib.format.read_array(f, allow_pickle=False)
    except DiffikError:
        raise
    except (zipfile.BadZipFile, *_READ_ERRORS) as e:
        raise bad(f"it is damaged or truncated ({type(e).__name__}: {str(e)[:120]})") from None
    return out


class Checkpoint:
    """A run's directory: ``done()`` lists finished chunks, ``write(i, arrays)``, ``read(i)``."""

    def __init__(self, path, run: dict):
        if isinstance(path, bytes) or not isinstance(path, str | os.PathLike) or not os.fspath(path):
            raise InvalidParameterError(
                f"invalid checkpoint: got {path!r:.80}; give the path of a directory (None for no checkpoint)"
            )
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InvalidParameterError(
                f"invalid checkpoint: cannot make the directory {self.path} ({e.strerror or e})"
            ) from None
        meta = self.path / "run.json"
        text = json.dumps(run, sort_keys=True, default=plain)
        if meta.exists():
            try:
                found = json.loads(meta.read_text())
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
                raise InvalidParameterError(
                    f"invalid checkpoint: {meta} cannot be read as a run description ({type(e).__name__}: "
                    f"{str(e)[:120]}); give a new directory, or remove this one to start over"
                ) from None
            if not isinstance(found, dict):
                raise InvalidParameterError(
                    f"invalid checkpoint: {meta} holds a JSON {type(found).__name__}, not a run description; give "
                    "a new directory, or remove this one to start over"
                )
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

    def done(self, chunks: int | None = None) -> set[int]:
        """Indices of the chunks whose results are on disk. A file named like a chunk that this run did not
        write (another number of digits, an index beyond the run's ``chunks``) is refused, naming it."""
        out = set()
        for name in os.listdir(self.path):
            if not (m := _CHUNK.match(name)):
                continue
            i = int(m.group(1))
            if name != self._file(i).name:
                raise InvalidParameterError(
                    f"invalid checkpoint: {self.path / name} is not a chunk this run writes (they are named like "
                    f"{self._file(i).name}); remove it"
                )
            if chunks is not None and i >= chunks:
                raise InvalidParameterError(
                    f"invalid checkpoint: {self.path / name} is chunk {i}, but this run has {chunks} chunks "
                    f"(0 to {chunks - 1}); remove it"
                )
            out.add(i)
        return out

    def write(self, i: int, arrays: dict) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=".chunk-", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)
            os.replace(tmp, self._file(i))
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def read(self, i: int, keys=None) -> dict:
        """Chunk ``i``'s arrays; a damaged chunk file raises InvalidParameterError naming it."""
        try:
            return read_npz(self._file(i), "checkpoint chunk", keys)
        except InvalidParameterError as e:
            raise InvalidParameterError(f"{e}; remove it and rerun to compute that chunk again") from None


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


__all__ = ["Checkpoint", "plain", "read_npz"]

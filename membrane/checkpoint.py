"""Checkpoint folders of table generation.

Finished chunks of columns, so a killed run resumes without losing them.

A folder is used or removed only if this program made it: it carries a
marker file. A folder that exists without the marker (and is not empty) is
refused before any work starts, so ``--checkpoint .`` or a folder holding
the user's files is never touched. Each chunk carries its own SHA-256 over
the table's description, its index and its arrays: on resume a chunk that is
truncated, bit-flipped, empty or from another place is recomputed, with a
note, never reused.
"""
import glob
import hashlib
import json
import os

import numpy as np

from .errors import InvalidInputError
from .io import atomic_write

MARKER = ".membrane-table-checkpoint"
SPEC = "spec.json"


def _digest(record_json, k, out, status):
    h = hashlib.sha256(record_json.encode())
    h.update(str(k).encode())
    h.update(np.ascontiguousarray(out, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(status, dtype="<i8").tobytes())
    return h.hexdigest()


def _inside(path, folder):
    path, folder = os.path.realpath(os.path.abspath(path)), os.path.realpath(folder)
    return path == folder or path.startswith(folder + os.sep)


class Checkpoint:
    """The saved columns of an interrupted table, and the record they belong to."""

    def __init__(self, folder, record_json, created_folder) -> None:
        self.folder, self.record_json, self.created_folder = folder, record_json, created_folder

    @classmethod
    def prepare(cls, folder, record, resume, protect=()):
        """Check, and make or clear, the folder before any work; protect.

        Paths (the output table) that must not lie inside it.
        """
        record_json = json.dumps(record, sort_keys=True)
        for path in protect:
            if _inside(path, folder):
                raise InvalidInputError(f"checkpoint folder {folder!r} would hold {path!r}, "
                                        "which it removes when done: give another --checkpoint")
        marker = os.path.join(folder, MARKER)
        if os.path.exists(folder) and not os.path.isdir(folder):
            raise InvalidInputError(f"checkpoint {folder!r} exists and is not a folder")
        if os.path.isdir(folder):
            if not os.path.exists(marker):
                if os.listdir(folder):
                    raise InvalidInputError(
                        f"checkpoint folder {folder!r} exists, is not empty and was not made "
                        "by this program: refusing to use it (or ever delete it)")
                if resume:
                    raise InvalidInputError(f"--resume: {folder!r} holds no checkpoint")
                return cls._start(folder, record_json, created_folder=False)
            created = cls._read_marker(marker)
            if resume:
                try:
                    with open(os.path.join(folder, SPEC)) as fh:
                        old = json.load(fh)
                except (OSError, ValueError):
                    old = None
                if old is None or json.dumps(old, sort_keys=True) != record_json:
                    raise InvalidInputError(f"--resume: the checkpoint folder {folder!r} was "
                                            "made for a different table (membrane, grid, "
                                            "tolerance or chunking)")
                return cls(folder, record_json, created)
            cls(folder, record_json, created)._clear()
            return cls._start(folder, record_json, created_folder=created)
        if resume:
            raise InvalidInputError(f"--resume: no checkpoint folder {folder!r} to resume from")
        os.makedirs(folder)
        return cls._start(folder, record_json, created_folder=True)

    @staticmethod
    def _read_marker(marker):
        try:
            with open(marker) as fh:
                return bool(json.load(fh).get("created_folder"))
        except (OSError, ValueError, AttributeError):
            return False  # a damaged marker: the folder is ours, but keep it

    @classmethod
    def _start(cls, folder, record_json, created_folder):
        def marker(tmp) -> None:
            with open(tmp, "w") as fh:
                json.dump({"made_by": "membrane-actuator table", "created_folder":
                           created_folder}, fh)
        atomic_write(os.path.join(folder, MARKER), marker)

        def spec(tmp) -> None:
            with open(tmp, "w") as fh:
                fh.write(record_json)
        atomic_write(os.path.join(folder, SPEC), spec)
        return cls(folder, record_json, created_folder)

    def _chunk(self, k):
        return os.path.join(self.folder, f"chunk-{k:05d}.npz")

    def save(self, k: int, out, status) -> None:
        """Save chunk ``k``'s outputs ``out`` and ``status``, atomically, with their digest."""
        digest = _digest(self.record_json, k, out, status)
        atomic_write(self._chunk(k), lambda tmp: np.savez(tmp, out=out, status=status,
                                                          digest=np.array(digest)),
                     suffix=".npz")

    def load(self, k: int, out_shape, status_shape):
        """(out, status, note).

        The chunk's arrays if it is whole and this table's; otherwise None arrays and a
        note saying why it is recomputed.
        """
        path = self._chunk(k)
        if not os.path.exists(path):
            return None, None, None
        try:
            with np.load(path, allow_pickle=False) as done:
                out, status, digest = done["out"], done["status"], str(done["digest"])
            ok = (out.shape == out_shape and status.shape == status_shape
                  and digest == _digest(self.record_json, k, out, status))
            why = "its hash does not match (damaged, or not this table's)"
        except Exception as exc:  # any unreadable file: truncated, empty, not an npz
            ok, why = False, f"unreadable ({type(exc).__name__})"
        if not ok:
            return None, None, f"chunk {k} of {self.folder!r} {why}: recomputed"
        return out, status, None

    def _clear(self) -> None:
        for path in glob.glob(os.path.join(self.folder, "chunk-*.npz")) + [
                os.path.join(self.folder, SPEC)]:
            if os.path.exists(path):
                os.unlink(path)

    def remove(self) -> None:
        """Remove what this program put there, and the folder if it made it."""
        self._clear()
        marker = os.path.join(self.folder, MARKER)
        if os.path.exists(marker):
            os.unlink(marker)
        if self.created_folder:
            try:
                os.rmdir(self.folder)
            except OSError:
                pass  # someone put something else there: leave it

"""Atomic file writing: a temporary file in the target folder, then rename.

A crash or a kill never leaves a half-written file under the final name.
"""
import os
import tempfile


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path, write, suffix: str = ""):
    """Call write(tmp_path) then move tmp_path to path (same folder, so the rename is atomic).

    The file gets the usual permissions (0666 less umask), not mkstemp's 0600.
    """
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix, dir=folder)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:  # named by the file asked for, not the temporary one
        raise OSError(exc.errno, exc.strerror or str(exc).replace(tmp, os.fspath(path)),
                      os.fspath(path)) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_json(path, obj, indent=None) -> None:
    """``obj`` as JSON at ``path``, written whole or not at all (atomic_write)."""
    import json

    def dump(tmp) -> None:
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=indent)
    atomic_write(path, dump)


TEXT_LIMIT = 1 << 20  # bytes: a material, scene or device profile (TOML) is a few kB
TABLE_TEXT_LIMIT = 64 << 20  # bytes: a CSV of heights or test data (an hour at 1 kHz)


def read_limited(path, limit, error, what: str):
    """Return the bytes of the file at ``path``, refusing one larger than ``limit``.

    Return the bytes of the file at path, read only if it holds at most limit bytes (a device
    such as /dev/zero, or a file of gigabytes, is refused before it fills the memory);
    error(message) is raised, naming the file and the limit, otherwise and when it cannot be
    read.
    """
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{what} {os.fspath(path)!r}: cannot be read: {exc.strerror or exc}") \
            from None
    if len(data) > limit:
        raise error(f"{what} {os.fspath(path)!r}: larger than the {limit / (1 << 20):g} MiB "
                    "such a file can be")
    return data

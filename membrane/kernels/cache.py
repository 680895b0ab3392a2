"""One stamp for every kernel's numba cache.

numba checks a cached function against its own file alone, yet a kernel's
compiled code holds copies of the kernels it calls, and calls the
integrator's C functions by name (integrator.py): after an edit to one
kernel file, the others' cached code is stale (a crash, where a C function's
arguments changed). So the caches are kept for one state of the whole
folder: the first kernel use of a process (integrator.ensure) compares a
hash of every kernel source with the one stored beside the caches, and
removes the folder's cache files if they differ. An installed package never
sees it change; a checkout being edited recompiles once per edit.
"""
import glob
import hashlib
import os
import tempfile

MARKER = "membrane-kernels.sha256"
_CHECKED: list[bool] = []


def sources_hash():
    """Give the hash of every kernel source in this folder."""
    folder = os.path.dirname(os.path.abspath(__file__))
    digest = hashlib.sha256()
    for path in sorted(glob.glob(os.path.join(folder, "*.py"))):
        with open(path, "rb") as fh:
            digest.update(os.path.basename(path).encode() + b"\0" + fh.read())
    return digest.hexdigest()


def check_once(kernel):
    """Make the kernels' cache folder agree with the sources, once a process.

    Make the kernels' cache folder (kernel's, a dispatcher of this folder) agree with the
    sources, once a process.
    """
    if _CHECKED:
        return
    _CHECKED.append(True)
    try:
        folder = kernel._cache._cache_path
    except AttributeError:  # plain Python (NUMBA_DISABLE_JIT) or another numba
        return
    marker = os.path.join(folder, MARKER)
    now = sources_hash()
    try:
        with open(marker) as fh:
            if fh.read().strip() == now:
                return
    except OSError:
        pass
    try:
        for path in glob.glob(os.path.join(folder, "*.nb[ic]")) + glob.glob(
                os.path.join(folder, "*.python-calls")):  # (as_python.PythonFirst's counts)
            os.unlink(path)
        os.makedirs(folder, exist_ok=True)
        write_whole(marker, now + "\n")
    except OSError:  # a read-only cache folder: numba keeps its own stamps there
        pass


def write_whole(path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (a temporary file beside it, renamed).

    membrane.io.atomic_write's way, here for the kernels' own files (this floor imports no
    other part of the package); an OSError is the caller's to take.
    """
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".tmp-")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def in_cache(kernel, *args) -> bool:
    """Return True if ``kernel`` has these arguments' signature in its on-disk cache.

    Return True if kernel (a numba dispatcher) has these arguments' signature in its on-disk
    cache for this processor; also True when that cannot be told (plain Python under
    NUMBA_DISABLE_JIT, or numba's cache layout changed): the question only decides whether to
    print a line, or whether to run the kernel as Python first (as_python.PythonFirst), and
    either answer gives the same results.
    """
    try:
        import numba
        signature = tuple(numba.typeof(a) for a in args)
        index = kernel._cache._cache_file._load_index()
        magic = kernel.targetctx.codegen().magic_tuple()
        return any(key[0] == signature and key[1] == magic for key in index)
    except Exception:  # noqa: BLE001 (any failure means: cannot tell)
        return True

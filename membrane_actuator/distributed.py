"""Work beyond one process on dask.distributed (issue 28).

A LocalCluster of worker processes by default, or the scheduler of an existing cluster (a lab
server's, dask-jobqueue's on a SLURM machine) by its address. No pool or queue of our own: dask
schedules, retries the tasks of a worker that died, and reports what is done.

Results are keyed (a run's parameters and seed) and each is written to disk
as it arrives, one file per key under the store's folder, under a temporary
name and moved into place: a killed campaign loses only the runs in flight,
a retried task writes the same file again (no row twice), and a resumed one
computes only the keys that have no file.

dask is the optional ``sweep`` extra; only the commands that use it import it.
"""
import contextlib
import json
import logging
import os

INSTALL = 'pip install "membrane-actuator[sweep]" (dask.distributed)'


class MissingExtra(ImportError):
    """dask.distributed is not installed."""


def need_dask():
    """Import dask.distributed, or say how to install it."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MissingExtra(f"this command runs on dask.distributed, which is not installed: "
                           f"{INSTALL}") from None


class DamagedResult(ValueError):
    """A stored result that is not one: truncated, empty, not JSON, or a link."""


class ResultStore:
    """Keyed results in a folder, one JSON file each.

    Parameters
    ----------
    folder : str or path
        Where the results go.
    create : bool
        Make the folder now (else at :meth:`create`, once the work starts).
    """

    def __init__(self, folder, create: bool = True) -> None:
        self.folder = os.fspath(folder)
        if create:
            self.create()

    def create(self) -> None:
        """Make the folder, if missing."""
        os.makedirs(self.folder, exist_ok=True)

    def path(self, key):
        """Return the file of a key's result."""
        return os.path.join(self.folder, f"{key}.json")

    def done(self):
        """Return the keys that have a result."""
        if not os.path.isdir(self.folder):
            return set()
        return {name[:-5] for name in os.listdir(self.folder)
                if name.endswith(".json") and not name.startswith(".")}

    def put(self, key, row) -> None:
        """Write one result under its key (whole or not at all)."""
        from membrane.io import atomic_write_json
        atomic_write_json(self.path(key), row)

    def get(self, key):
        """Return one result, refusing a file that is not one.

        One result; DamagedResult naming the file if it is not one (the store writes plain
        files, whole: a link or a torn file was put there by something else).
        """
        path = self.path(key)
        if os.path.islink(path):
            raise DamagedResult(f"{path} is a symbolic link, not a result this store wrote")
        try:
            with open(path) as fh:
                return json.load(fh)
        except (OSError, ValueError) as exc:
            raise DamagedResult(f"{path} is damaged ({type(exc).__name__}: {exc})") from None


@contextlib.contextmanager
def client(scheduler=None, workers=None):
    """Return a dask Client.

    Of the scheduler at ``scheduler`` (an address such as ``tcp://127.0.0.1:8786``), else of a
    LocalCluster of ``workers`` processes (default: the cores), one thread each (a replay or a
    felupe solve is one core's work, and numba's and BLAS's threads stay single).
    """
    need_dask()
    from distributed import Client, LocalCluster
    if scheduler is not None:
        c = Client(scheduler, timeout="30s")
        try:
            yield c
        finally:
            c.close()
        return
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    try:
        with Client(cluster) as c:
            yield c
    finally:
        cluster.close()


def dashboard(c):
    """Return the dashboard's address, or None where it does not run (no bokeh)."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    try:
        return c.dashboard_link
    except Exception:  # noqa: BLE001 - a scheduler without the dashboard service
        return None


def run_keyed(c, fn, items, store, progress=None, what: str = "run") -> None:
    """Run ``fn(*args)`` for each ``(key, args)`` of ``items`` on the cluster.

    Each result stored under its key as it arrives. A task that raises stops the rest (the
    results so far stay stored) and is raised again.

    Parameters
    ----------
    c : distributed.Client
        From :func:`client`.
    fn : callable
        An importable function (the workers import it).
    items : list of (str, tuple)
        The keys not yet done, with their arguments.
    store : ResultStore
        Where each result goes.
    progress : callable, optional
        Called once per stored result.
    what : str
        The tasks' name on the dashboard.
    """
    from distributed import as_completed
    futures = {c.submit(fn, *args, key=f"{what}-{key}", pure=False, retries=2): key
               for key, args in items}
    try:
        for future in as_completed(futures):
            store.put(futures[future], future.result())
            if progress is not None:
                progress()
    finally:
        for future in futures:
            future.cancel()

"""A fork server for the suite's command-line runs (cli_helpers.run_cli).

Each command still runs in its own process, with its own stdin, stdout,
stderr, working folder and exit status, and its kernels loaded (or compiled)
by itself: what the server saves is the interpreter's start and the imports
(numpy, numba's own set-up, pandas, the package), about 0.8 s of CPU a run,
over two hundred runs. It is a fresh interpreter started once per test
process, that imports and then only forks: it runs no kernel and starts no
thread, so each child begins as a new process would, with nothing compiled,
loaded or running. Runs that change the environment (NUMBA_CACHE_DIR, say)
take a fresh interpreter instead (run_cli), as do the tests of what a fresh
install or a fresh process does (the README's commands, the wheel, the
start-up message, signals).

Protocol, over a Unix socket pair (SOCK_SEQPACKET: one message a send): a request is one JSON message (argv,
cwd, the environment) sent with the child's stdout and stderr descriptors (SCM_RIGHTS); the
server answers with the child's pid, then with its exit status as
subprocess gives it (negative: killed by that signal).
"""
import json
import os
import signal
import socket
import sys
import traceback


def _preload():
    # as the command line sets it before numpy loads (membrane_actuator.cli.main)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import numpy  # noqa: F401
    import pandas  # noqa: F401
    import pyarrow.parquet  # noqa: F401
    import numba  # noqa: F401

    import controller.link.stream  # noqa: F401
    import controller.replay.run  # noqa: F401
    import membrane.model  # noqa: F401
    import membrane.tables  # noqa: F401
    import membrane_actuator.cli.main  # noqa: F401
    # numba's own set-up of its compiler, which it does at the first kernel
    # a process loads or compiles (0.7 s): done here on a trivial function,
    # not one of the package's, so nothing of the package is loaded
    numba.njit(lambda x: x + 1)(1)


def _child(request, fds, root):
    out, err = fds
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(out, 1)
    os.dup2(err, 2)
    for fd in (null, out, err):
        os.close(fd)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGPIPE):
        signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT
                      else signal.SIG_DFL)
    os.environ.clear()
    os.environ.update(request["env"])
    os.chdir(request["cwd"])
    sys.argv = [os.path.join(root, "cli.py"), *request["argv"]]
    from membrane_actuator.cli import main
    try:
        code = main()
    except SystemExit as exc:
        code = exc.code
    except BaseException:  # noqa: BLE001 (what python would print and exit with)
        traceback.print_exc()
        code = 1
    if code is None:
        code = 0
    elif not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def serve(sock, root):
    _preload()
    sock.sendall(b"ready\n")
    while True:
        msg, fds, _, _ = socket.recv_fds(sock, 1 << 20, 2)
        if not msg:
            return
        request = json.loads(msg)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            sock.close()
            _child(request, fds, root)
        for fd in fds:
            os.close(fd)
        sock.sendall(f"{pid}\n".encode())
        _, status = os.waitpid(pid, 0)
        sock.sendall(f"{os.waitstatus_to_exitcode(status)}\n".encode())


if __name__ == "__main__":
    serve(socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET, fileno=int(sys.argv[1])),
          sys.argv[2])

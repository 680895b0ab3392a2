import json
import os
import pty
import select
import signal
import socket
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

COMPILE_NOTICE = "for this processor, once"  # (membrane/compile_notice.py's words)


def error_lines(stderr):
    """stderr's lines but a compile notice: on an empty cache (a clean clone's first run
    of a kernel) the command says it compiles before its own message, a line of its own."""
    return [line for line in stderr.strip().splitlines() if COMPILE_NOTICE not in line]


def run_cli(*args, timeout=300, env=None, cwd=ROOT, fresh=False):
    """cli.py with these arguments in a process of its own: forked from the
    test process's fork server (cli_zygote.py: the imports done once), or a
    fresh interpreter where the environment changes or fresh=True."""
    args = [str(a) for a in args]
    full_env = dict(os.environ)
    full_env.update({k: str(v) for k, v in (env or {}).items()})
    if fresh or not hasattr(os, "fork") or not _zygote().serves(full_env):
        return subprocess.run([sys.executable, os.path.join(ROOT, "cli.py"), *args],
                              capture_output=True, text=True, timeout=timeout, cwd=cwd,
                              env=full_env)
    return _zygote().run(args, os.fspath(cwd), full_env, timeout)


# what an interpreter reads of its environment as it starts and imports
# (numba's configuration, BLAS threads): a run that changes one of these
# takes a fresh interpreter
AT_START = ("NUMBA_", "PYTHON", "OPENBLAS_", "OMP_", "MKL_")


class _Zygote:
    def __init__(self):
        here, there = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.proc = subprocess.Popen(
            [sys.executable, os.path.join(ROOT, "tests", "cli_zygote.py"), str(there.fileno()),
             ROOT], pass_fds=(there.fileno(),), cwd=ROOT)
        there.close()
        self.sock = here
        self.lines = here.makefile("rb")
        ready = self.lines.readline()
        assert ready == b"ready\n", f"the fork server did not start: {ready!r}"
        self.env = dict(os.environ)

    def serves(self, env):
        """Whether a run in env may be forked from this server."""
        keys = {k for k in set(env) | set(self.env) if k.startswith(AT_START)}
        return all(env.get(k) == self.env.get(k) for k in keys)

    def run(self, args, cwd, env, timeout):
        outputs = [os.pipe(), os.pipe()]
        request = json.dumps({"argv": args, "cwd": cwd, "env": env}).encode()
        socket.send_fds(self.sock, [request], [w for _, w in outputs])
        for _, w in outputs:
            os.close(w)
        child = int(self.lines.readline())
        chunks = {r: [] for r, _ in outputs}
        deadline = time.monotonic() + timeout
        open_fds = [r for r, _ in outputs]
        while open_fds:
            left = deadline - time.monotonic()
            if left <= 0:
                os.kill(child, signal.SIGKILL)
                self.lines.readline()
                for fd in open_fds:
                    os.close(fd)
                raise subprocess.TimeoutExpired(["cli.py", *args], timeout)
            ready, _, _ = select.select(open_fds, [], [], left)
            for fd in ready:
                data = os.read(fd, 65536)
                if data:
                    chunks[fd].append(data)
                else:
                    os.close(fd)
                    open_fds.remove(fd)
        code = int(self.lines.readline())
        out, err = (b"".join(chunks[r]).decode(errors="replace") for r, _ in outputs)
        return subprocess.CompletedProcess(["cli.py", *args], code, out, err)


_ZYGOTES = {}


def _zygote():
    """The fork server of this process (made at the first run)."""
    pid = os.getpid()
    if pid not in _ZYGOTES:
        _ZYGOTES[pid] = _Zygote()
    return _ZYGOTES[pid]


def run_json(*args):
    proc = run_cli(*args, "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def run_on_a_terminal(*args, cwd=ROOT):
    """Run cli.py with stdout and stderr a pseudo-terminal; all it wrote."""
    pid, fd = pty.fork()
    if pid == 0:  # child
        os.chdir(cwd)
        os.execv(sys.executable, [sys.executable, os.path.join(ROOT, "cli.py"), *map(str, args)])
    chunks = []
    while True:
        try:
            data = os.read(fd, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, b"".join(chunks).decode(errors="replace")
    return b"".join(chunks).decode(errors="replace")

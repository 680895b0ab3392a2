"""Lines between a client and a server that hold one of the server's replies:
the late reply of a slow or busy module, as the link issue found it
(tests/test_link_peers.py). A line keeps its bytes' order, so everything the
server sends behind the held reply waits with it.

``PtyLinePair``: two pseudo-terminals and a relay thread (the server opens one
path, the client the other); ``HoldingProxy``: a TCP proxy in front of a
server's address. Both count the server's chunks (one a reply: a server writes
a frame at once) and hold the ``hold_at``-th for ``hold_s``.
"""
import collections
import os
import select
import socket
import threading
import time
import tty

SPACING_S = 0.005

class _Holder:
    def __init__(self, hold_at, hold_s, drop_at=None):
        self.hold_at, self.hold_s, self.drop_at = hold_at, hold_s, drop_at
        self.replies = 0
        self.queue = collections.deque()  # (release time, bytes), in order

    def from_server(self, data):
        self.replies += 1
        if self.replies == self.drop_at:  # lost on the line
            return
        now = time.monotonic()
        release = now + self.hold_s if self.replies == self.hold_at else now
        if self.queue:  # behind a held reply: after it
            release = max(release, self.queue[-1][0] + SPACING_S)
        self.queue.append((release, data))

    def due(self):
        out, now = [], time.monotonic()
        while self.queue and self.queue[0][0] <= now:
            out.append(self.queue.popleft()[1])
        return out

    def wait_s(self, default):
        if not self.queue:
            return default
        return max(min(self.queue[0][0] - time.monotonic(), default), 0.0)


def _pty():
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


class PtyLinePair:
    """``server_path`` for the server, ``client_path`` for the client."""

    def __init__(self, hold_at=None, hold_s=0.0, drop_at=None):
        self.server, self.client = _pty(), _pty()
        self.holder = _Holder(hold_at, hold_s, drop_at)
        self.closed = False
        self.thread = threading.Thread(target=self._relay, daemon=True)
        self.thread.start()

    server_path = property(lambda self: self.server[2])
    client_path = property(lambda self: self.client[2])

    def _relay(self):
        ms, mc = self.server[0], self.client[0]
        while not self.closed:
            try:
                ready, _, _ = select.select([ms, mc], [], [], self.holder.wait_s(0.02))
            except (OSError, ValueError):
                return
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except OSError:
                    time.sleep(0.005)
                    continue
                if fd == mc:
                    os.write(ms, data)
                else:
                    self.holder.from_server(data)
            for data in self.holder.due():
                try:
                    os.write(mc, data)
                except OSError:
                    pass

    def close(self):
        self.closed = True
        self.thread.join(1.0)
        for fd in self.server[:2] + self.client[:2]:
            try:
                os.close(fd)
            except OSError:
                pass


class HoldingProxy:
    """A TCP proxy on ``url`` (scheme://127.0.0.1:PORT) to ``target``
    (host, port), one client at a time."""

    def __init__(self, target, scheme, hold_at=None, hold_s=0.0, drop_at=None):
        self.target = target
        self.holder = _Holder(hold_at, hold_s, drop_at)
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.url = f"{scheme}127.0.0.1:{self.listener.getsockname()[1]}"
        self.closed = False
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self.closed:
            ready, _, _ = select.select([self.listener], [], [], 0.05)
            if not ready:
                continue
            client, _ = self.listener.accept()
            server = socket.create_connection(self.target)
            try:
                self._relay(client, server)
            except OSError:
                pass
            finally:
                client.close()
                server.close()

    def _relay(self, client, server):
        while not self.closed:
            ready, _, _ = select.select([client, server], [], [], self.holder.wait_s(0.02))
            for s in ready:
                data = s.recv(4096)
                if not data:
                    return
                if s is client:
                    server.sendall(data)
                else:
                    self.holder.from_server(data)
            for data in self.holder.due():
                client.sendall(data)

    def close(self):
        self.closed = True
        self.thread.join(1.0)
        self.listener.close()

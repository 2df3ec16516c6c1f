#!/usr/bin/env python3
"""Bounded load test of flarerigd --http (issue #30), loopback only, stops by itself.

   http_load_test.py BIN_DIR [RESULT_JSON]

Starts `flarerigd --sim --http 127.0.0.1:0` on a fresh root, then at once: 500 idle SSE streams (with the
token), 200 slowloris clients (no token, one header line a second, reconnecting when cut), 1,000
token-less connects (half send a request, half stay silent). Meanwhile a prober asks GET /api/status with
the token every 20 ms (from a process of its own), alternately on one keep-alive connection and on a
fresh one. Passes when the
status p99 is <= 100 ms, no probe fails, every slowloris connection was cut by the header deadline, the
SSE streams are still open, and SIGTERM with all of it connected exits within 2 s. Python's standard
library only."""
import asyncio
import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time

SSE, SLOWLORIS, CONNECTS = 500, 200, 1000
PROBE_SECONDS, PROBE_EVERY = 8.0, 0.02
HEADER_DEADLINE = 5.0  # flarerigd's default
P99_LIMIT_MS, SIGTERM_LIMIT_S = 100.0, 2.0


def raise_fd_limit(need):
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = need if hard == resource.RLIM_INFINITY else min(hard, need)
    if soft < want:
        resource.setrlimit(resource.RLIMIT_NOFILE, (want, hard))
    return resource.getrlimit(resource.RLIMIT_NOFILE)[0]


async def read_reply(reader):
    """One HTTP/1.1 reply with Content-Length (what flarerigd sends to everything but streams)."""
    head = await reader.readuntil(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    length = 0
    for line in head.split(b"\r\n"):
        if line.lower().startswith(b"content-length:"):
            length = int(line.split(b":", 1)[1])
    body = await reader.readexactly(length) if length else b""
    return status, body


class Load:
    def __init__(self, port, token):
        self.port, self.token = port, token
        self.host = f"127.0.0.1:{port}"
        self.stop = asyncio.Event()
        self.sse_open = 0
        self.sse_failed = 0
        self.slow_cut_after = []   # seconds from connect to the server's close
        self.slow_never_cut = 0
        self.connect_statuses = {}
        self.connect_errors = 0
        self.tasks = []

    async def sse(self):
        try:
            r, w = await asyncio.open_connection("127.0.0.1", self.port)
            w.write(f"GET /api/events HTTP/1.1\r\nHost: {self.host}\r\nX-Flarerig-Token: {self.token}\r\n\r\n".encode())
            await w.drain()
            got = b""
            while b'"event":"status"' not in got:
                chunk = await r.read(4096)
                if not chunk:
                    raise ConnectionError("closed before the status event")
                got += chunk
            self.sse_open += 1
            try:
                while not self.stop.is_set():  # idle: read what comes (heartbeats), never answer
                    if not await r.read(4096):
                        break
            finally:
                self.sse_open -= 1
            w.close()
        except (OSError, asyncio.IncompleteReadError, ConnectionError):
            self.sse_failed += 1

    async def slowloris(self):
        while not self.stop.is_set():
            try:
                r, w = await asyncio.open_connection("127.0.0.1", self.port)
                t0 = time.monotonic()
                w.write(f"GET /api/status HTTP/1.1\r\nHost: {self.host}\r\n".encode())
                await w.drain()
                n = 0
                while not self.stop.is_set():
                    try:
                        data = await asyncio.wait_for(r.read(1024), 1.0)
                        if not data:
                            self.slow_cut_after.append(time.monotonic() - t0)
                            break
                    except asyncio.TimeoutError:
                        w.write(f"X-Slow-{n}: {'a' * 8}\r\n".encode())  # never the blank line
                        n += 1
                        await w.drain()
                else:
                    if time.monotonic() - t0 > HEADER_DEADLINE + 2:
                        self.slow_never_cut += 1
                w.close()
            except OSError:
                await asyncio.sleep(0.2)

    async def connect(self, i):
        try:
            r, w = await asyncio.open_connection("127.0.0.1", self.port)
            if i % 2 == 0:
                w.write(f"GET /api/status HTTP/1.1\r\nHost: {self.host}\r\n\r\n".encode())
                await w.drain()
                status, _ = await asyncio.wait_for(read_reply(r), 10)
                self.connect_statuses[status] = self.connect_statuses.get(status, 0) + 1
            else:  # silent: cut by the pending cap or the header deadline
                await asyncio.wait_for(r.read(1), HEADER_DEADLINE + 5)
                self.connect_statuses["silent_closed"] = self.connect_statuses.get("silent_closed", 0) + 1
            w.close()
        except (OSError, asyncio.IncompleteReadError, asyncio.TimeoutError) as e:
            self.connect_errors += 1
            kind = f"{'request' if i % 2 == 0 else 'silent'}: {type(e).__name__}"
            self.connect_statuses[kind] = self.connect_statuses.get(kind, 0) + 1


def probe_process(port, token, seconds):
    """The prober, in a process of its own (blocking sockets), so that the load generator's event loop
    does not add its own delays to the figures. Prints {"times": [ms...], "failures": n}."""
    import socket
    host = f"127.0.0.1:{port}"
    req = f"GET /api/status HTTP/1.1\r\nHost: {host}\r\nX-Flarerig-Token: {token}\r\n\r\n".encode()

    def reply(s, buf):
        while b"\r\n\r\n" not in buf:
            c = s.recv(65536)
            if not c:
                raise ConnectionError("closed")
            buf += c
        head, _, rest = buf.partition(b"\r\n\r\n")
        length = 0
        for line in head.split(b"\r\n"):
            if line.lower().startswith(b"content-length:"):
                length = int(line.split(b":", 1)[1])
        while len(rest) < length:
            c = s.recv(65536)
            if not c:
                raise ConnectionError("closed")
            rest += c
        return int(head.split(b" ", 2)[1]), rest[:length], rest[length:]

    times, failures, keep, left = [], 0, None, b""
    end = time.monotonic() + seconds
    i = 0
    while time.monotonic() < end:
        fresh = i % 2 == 1
        i += 1
        t0 = time.monotonic()
        try:
            if fresh:
                s = socket.create_connection(("127.0.0.1", port), timeout=5)
                buf = b""
            else:
                if keep is None:
                    keep, left = socket.create_connection(("127.0.0.1", port), timeout=5), b""
                s, buf = keep, left
            s.sendall(req)
            status, body, rest = reply(s, buf)
            if status != 200 or not json.loads(body).get("ok"):
                failures += 1
            if fresh:
                s.close()
            else:
                left = rest
        except (OSError, ConnectionError, ValueError):
            failures += 1
            if not fresh:
                keep = None
        times.append((time.monotonic() - t0) * 1000)
        time.sleep(PROBE_EVERY)
    print(json.dumps({"times": times, "failures": failures}))


async def probe(port, token, seconds):
    p = await asyncio.create_subprocess_exec(sys.executable, os.path.abspath(__file__), "--probe", str(port), token, str(seconds),
                                             stdout=asyncio.subprocess.PIPE)
    out, _ = await p.communicate()
    r = json.loads(out)
    return r["times"], r["failures"]


def percentile(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(p / 100 * (len(s) - 1))))]


async def main(bin_dir, result_path):
    limit = raise_fd_limit(8192)
    if limit < 4096:
        print(f"http load test: the fd limit is {limit}; it needs 4096 (ulimit -n)")
        return 77
    root = tempfile.mkdtemp(prefix="flarerig-load-")
    daemon = subprocess.Popen([os.path.join(bin_dir, "flarerigd"), "--root", root, "--sim", "--socket", os.path.join(root, "d.sock"),
                               "--http", "127.0.0.1:0"], stdout=subprocess.PIPE, stderr=open(os.path.join(root, "daemon.log"), "w"), text=True)
    try:
        url = ""
        t_start = time.monotonic()
        while "open the operator page:" not in url:
            url = daemon.stdout.readline()
            if not url and daemon.poll() is not None or time.monotonic() - t_start > 30:
                print("http load test: flarerigd did not start;", open(os.path.join(root, "daemon.log")).read()[-2000:])
                return 1
        address = url.split("http://", 1)[1]
        port = int(address.split("/", 1)[0].rsplit(":", 1)[1])
        token = address.split("token=", 1)[1].strip()
        load = Load(port, token)

        quiet, _ = await probe(port, token, 2.0)  # the same probe without the load, for the record
        sse = [asyncio.create_task(load.sse()) for _ in range(SSE)]
        for _ in range(100):
            if load.sse_open + load.sse_failed >= SSE:
                break
            await asyncio.sleep(0.1)
        slow = [asyncio.create_task(load.slowloris()) for _ in range(SLOWLORIS)]
        await asyncio.sleep(0.5)
        connects = [asyncio.create_task(load.connect(i)) for i in range(CONNECTS)]
        times, failures = await probe(port, token, PROBE_SECONDS)
        await asyncio.gather(*connects)
        sse_open_before_term = load.sse_open

        # SIGTERM with the streams and the slowloris clients still connected.
        t0 = time.monotonic()
        daemon.send_signal(signal.SIGTERM)
        try:
            rc = daemon.wait(timeout=30)
        except subprocess.TimeoutExpired:
            daemon.kill()
            rc = daemon.wait()
        term_s = time.monotonic() - t0
        load.stop.set()
        for t in sse + slow:
            t.cancel()
        await asyncio.gather(*sse, *slow, return_exceptions=True)

        res = {
            "sse_streams": SSE, "sse_open_at_end": sse_open_before_term, "sse_failed": load.sse_failed,
            "slowloris": SLOWLORIS, "slowloris_cuts": len(load.slow_cut_after),
            "slowloris_cut_after_max_s": round(max(load.slow_cut_after), 2) if load.slow_cut_after else None,
            "slowloris_never_cut": load.slow_never_cut,
            "tokenless_connects": CONNECTS, "tokenless_outcomes": {str(k): v for k, v in load.connect_statuses.items()},
            "tokenless_errors": load.connect_errors,
            "idle_status_p99_ms": round(percentile(quiet, 99), 2),
            "status_probes": len(times), "status_failures": failures,
            "status_p50_ms": round(percentile(times, 50), 2), "status_p99_ms": round(percentile(times, 99), 2),
            "status_max_ms": round(max(times), 2), "sigterm_exit_s": round(term_s, 3), "exit_code": rc,
            "fd_limit": limit,
        }
        print(json.dumps(res, indent=1))
        if result_path:
            os.makedirs(os.path.dirname(result_path) or ".", exist_ok=True)
            with open(result_path, "w") as f:
                json.dump(res, f, indent=1)
        problems = []
        if res["status_p99_ms"] > P99_LIMIT_MS: problems.append(f"/api/status p99 {res['status_p99_ms']} ms > {P99_LIMIT_MS} ms")
        if failures: problems.append(f"{failures} status probe(s) failed")
        if load.sse_failed or sse_open_before_term < SSE: problems.append(f"SSE streams: {sse_open_before_term} of {SSE} open, {load.sse_failed} failed")
        if not load.slow_cut_after: problems.append("no slowloris connection was cut")
        elif max(load.slow_cut_after) > HEADER_DEADLINE + 1.5: problems.append(f"a slowloris connection lived {max(load.slow_cut_after):.1f} s")
        if load.slow_never_cut: problems.append(f"{load.slow_never_cut} slowloris connection(s) never cut")
        # Every token-less request gets 401 or, in the flood, is cut unanswered (the oldest header-less ones go).
        if any(isinstance(k, int) and k != 401 for k in load.connect_statuses) or not load.connect_statuses.get(401):
            problems.append(f"token-less requests: {load.connect_statuses}")
        if term_s > SIGTERM_LIMIT_S: problems.append(f"SIGTERM took {term_s:.2f} s > {SIGTERM_LIMIT_S} s")
        if rc != 0: problems.append(f"flarerigd exited {rc}")
        for p in problems:
            print("FAIL:", p)
        print("http load test:", "passed" if not problems else f"{len(problems)} failure(s)")
        return 1 if problems else 0
    finally:
        if daemon.poll() is None:
            daemon.kill()
            daemon.wait()
        subprocess.run(["rm", "-rf", root])


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--probe":
        probe_process(int(sys.argv[2]), sys.argv[3], float(sys.argv[4]))
        sys.exit(0)
    if len(sys.argv) < 2:
        print(__doc__)
        sys.exit(2)
    try:
        sys.exit(asyncio.run(asyncio.wait_for(main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else ""), 120)))
    except asyncio.TimeoutError:
        print("FAIL: the load test did not finish in 120 s")
        sys.exit(1)

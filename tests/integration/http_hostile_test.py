#!/usr/bin/env python3
"""Issue #30's reproductions against the real flarerigd, loopback only, each bounded in time.

   http_hostile_test.py BIN_DIR

Each check failed on the daemon before #30 (cpp-httplib with a fixed pool, no root lock):
  - 40 slowloris connections without a token, then 40 event streams with it: /api/ping still answers;
  - a chunked body far past the limit is cut (the daemon's memory stays put), a Content-Length one gets 413;
  - a second daemon on the same port, and a second daemon on the same root, are refused;
  - SIGTERM with 50 streams and 40 slowloris connections exits within 2 s;
  - max_light_sources=4294967296 and an id that overflows are 400s (no exception text in a header);
  - a SIGKILLed daemon, not yet reaped (a zombie), does not keep its root from a restart."""
import os
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/bin"
failures = 0
passes = 0


def check(name, ok, detail=""):
    global failures, passes
    if ok:
        passes += 1
    else:
        failures += 1
        print(f"FAIL: {name} {detail}")


def start(root, http="127.0.0.1:0", extra=()):
    os.makedirs(root, exist_ok=True)
    log = open(os.path.join(root, "..", os.path.basename(root) + ".log"), "w")
    p = subprocess.Popen([os.path.join(BIN, "flarerigd"), "--root", root, "--sim", "--socket", root + ".sock", "--http", http, *extra],
                         stdout=subprocess.PIPE, stderr=log, text=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 30:
        line = p.stdout.readline()
        if "open the operator page:" in line:
            addr = line.split("http://", 1)[1]
            return p, int(addr.split("/", 1)[0].rsplit(":", 1)[1]), addr.split("token=", 1)[1].strip()
        if not line and p.poll() is not None:
            break
    return p, None, None


def log_of(root):
    return open(os.path.join(root, "..", os.path.basename(root) + ".log")).read()


def request(port, path, token=None, method="GET", timeout=3.0):
    """(status, headers text, body) or (None, error, b'')."""
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        s.settimeout(timeout)
        head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
        if token:
            head += f"X-Flarerig-Token: {token}\r\n"
        if method == "POST":
            head += "Content-Length: 0\r\n"
        s.sendall((head + "\r\n").encode())
        data = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
        s.close()
        h, _, body = data.partition(b"\r\n\r\n")
        return int(h.split(b" ", 2)[1]), h.decode(errors="replace"), body
    except (OSError, IndexError, ValueError) as e:
        return None, str(e), b""


def slowloris(port, n, stop, cut):
    def one():
        while not stop.is_set():
            try:
                s = socket.create_connection(("127.0.0.1", port), timeout=5)
                s.sendall(f"GET /api/ping HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode())
                t0 = time.monotonic()
                s.settimeout(1.0)
                k = 0
                while not stop.is_set():
                    try:
                        if not s.recv(1024):
                            cut.append(time.monotonic() - t0)
                            break
                    except socket.timeout:
                        s.sendall(f"X-{k}: slow\r\n".encode())
                        k += 1
                s.close()
            except OSError:
                time.sleep(0.2)
    threads = [threading.Thread(target=one, daemon=True) for _ in range(n)]
    for t in threads:
        t.start()
    return threads


def streams(port, token, n):
    out = []
    for _ in range(n):
        s = socket.create_connection(("127.0.0.1", port), timeout=2)
        s.sendall(f"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Flarerig-Token: {token}\r\n\r\n".encode())
        out.append(s)
    ok = 0
    deadline = time.monotonic() + 10  # bounded on a daemon that never answers (the one before #30)
    for s in out:
        try:
            s.settimeout(max(0.05, deadline - time.monotonic()))
            got = b""
            while b'"event":"status"' not in got:
                c = s.recv(4096)
                if not c:
                    break
                got += c
            ok += b'"event":"status"' in got
        except OSError:
            pass
    return out, ok


def rss_kb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def main():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, 4096), hard))
    work = tempfile.mkdtemp(prefix="flarerig-hostile-")
    procs = []
    try:
        a_root = os.path.join(work, "a")
        a, port, token = start(a_root)
        procs.append(a)
        check("the daemon starts with --http", port is not None, log_of(a_root)[-1000:])
        if port is None:
            return 1

        # 1. Slowloris without a token, then event streams with it: the page stays answered.
        stop, cut = threading.Event(), []
        slow = slowloris(port, 40, stop, cut)
        time.sleep(1.5)
        t0 = time.monotonic()
        st, _, _ = request(port, "/api/ping", token)
        check("#30.1 /api/ping answers with 40 slowloris clients connected", st == 200 and time.monotonic() - t0 < 1.0, f"status {st}")
        socks, ok = streams(port, token, 40)
        check("#30.1 40 event streams all open", ok == 40, f"{ok} of 40")
        t0 = time.monotonic()
        st, _, _ = request(port, "/api/ping", token)
        check("#30.1 /api/ping answers with 40 event streams and 40 slowloris", st == 200 and time.monotonic() - t0 < 1.0, f"status {st}")
        time.sleep(5.5)
        check("#30.1 slowloris connections are cut by the whole-header deadline (5 s)", len(cut) >= 40 and max(cut) < 6.5,
              f"{len(cut)} cut, longest {max(cut) if cut else None}")

        # 6. SIGTERM with 50 streams and 40 slowloris connected.
        more, ok2 = streams(port, token, 10)
        t0 = time.monotonic()
        a.send_signal(signal.SIGTERM)
        try:
            rc = a.wait(timeout=30)
        except subprocess.TimeoutExpired:
            a.kill()
            rc = a.wait()
        took = time.monotonic() - t0
        check("#30.6 SIGTERM with 50 event streams and 40 slowloris exits within 2 s", took <= 2.0 and rc == 0, f"{took:.2f} s, rc {rc}")
        stop.set()
        for s in socks + more:
            s.close()
        for t in slow:
            t.join(timeout=3)

        # 3. Bodies past the limit, on both transfer encodings.
        a, port, token = start(a_root)
        procs.append(a)
        before = rss_kb(a.pid)
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        s.sendall(f"POST /api/ping HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Flarerig-Token: {token}\r\nContent-Type: application/json\r\n"
                  "Transfer-Encoding: chunked\r\n\r\n".encode())
        chunk = b"%x\r\n" % (1 << 20) + b" " * (1 << 20) + b"\r\n"
        sent = 0
        try:
            for _ in range(512):  # up to 512 MB
                s.sendall(chunk)
                sent += 1
        except OSError:
            pass
        s.close()
        grown = rss_kb(a.pid) - before
        check("#30.3 a chunked body past the limit is cut", sent < 64, f"{sent} MB were accepted")
        check("#30.3 ... and the daemon's memory stays put", grown < 64 * 1024, f"RSS grew {grown} kB")
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        s.sendall(f"POST /api/ping HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Flarerig-Token: {token}\r\nContent-Length: 104857600\r\n\r\n".encode())
        s.settimeout(5)
        try:
            reply = s.recv(4096)
        except OSError:
            reply = b""
        s.close()
        check("#30.3 a 100 MB Content-Length body gets 413", reply.startswith(b"HTTP/1.1 413"), reply[:60])
        st, _, _ = request(port, "/api/ping", token)
        check("the daemon still serves after both", st == 200, f"status {st}")

        # 7. Numbers that do not fit.
        st, head, body = request(port, "/api/catalog/pairs?max_light_sources=4294967296", token)
        check("#30.7 max_light_sources=4294967296 is refused", st == 400 and b"out of range" in body, f"{st} {body[:120]}")
        st, head, body = request(port, "/api/catalog/pair/99999999999999999999999", token)
        check("#30.7 an id that overflows is a 400 without exception text", st == 400 and "EXCEPTION_WHAT" not in head, f"{st} {head}")

        # 4. One daemon per port, one daemon per root.
        b_root = os.path.join(work, "b")
        b, bport, _ = start(b_root, http=f"127.0.0.1:{port}")
        procs.append(b)
        rc = b.wait(timeout=20) if bport is None else None
        check("#30.4 a second daemon on the same HTTP port is refused", bport is None and rc != 0 and "cannot listen" in log_of(b_root),
              log_of(b_root)[-400:])
        c, cport, _ = start(a_root)
        procs.append(c)
        rc = c.wait(timeout=20) if cport is None else None
        check("#30.4 a second daemon on the same root is refused, naming the holder",
              cport is None and rc == 4 and f"in use by flarerigd PID {a.pid}" in log_of(a_root), log_of(a_root)[-400:])

        # 5. SIGKILL, not reaped (a zombie): the restart gets the root.
        a.kill()
        time.sleep(0.3)
        d, dport, _ = start(a_root)
        procs.append(d)
        check("#30.5 a restart after SIGKILL (the old PID a zombie) is not refused", dport is not None, log_of(a_root)[-400:])
        a.wait()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        subprocess.run(["rm", "-rf", work])
    print(f"http hostile test: {passes} passed, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

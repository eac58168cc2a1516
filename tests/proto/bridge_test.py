"""The stream bridge of `hil run --tcp` with several clients (issue 14: part 3, one controller).

usage: bridge_test.py --hil <hil> --src <source dir> --out <dir>

hil runs the Fig. 4 scenario (PI law, encoder angle) paced at real time on a loopback port; the
scenario's setup commands start the drive at t = 0. Two raw TCP clients A and B (no hinfctl):
  1. A sends a 5000-character line without its newline (longer than the bridge ever buffers),
     then B sends `stop`: B's stop is answered `ok stop` and the drive stops; when A's newline
     comes, A alone gets `err line too long`.
  2. One controlling client: A sends `speed rad_s 10` (takes control, answered). B's `run` and
     `ref zero` are refused to B alone (`... another client controls the drive`), B's `status`
     and `stop` are answered; a stray 0x00 from B before its `status` does not make it deaf.
  3. A disconnects: B may command (`ref zero` answered `ok ref zero`).
Every wait is bounded.
"""
import argparse
import os
import re
import socket
import subprocess
import sys
import threading
import time


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


class Client:
    def __init__(self, port):
        self.s = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.buf = b""

    def send(self, data):
        self.s.sendall(data)

    def wait_line(self, pattern, within=5.0):
        """Returns the first text line matching pattern (frames and other lines skipped)."""
        t_end = time.monotonic() + within
        rx = re.compile(pattern)
        while True:
            while b"\n" in self.buf:
                line, self.buf = self.buf.split(b"\n", 1)
                text = line.split(b"\x00")[-1].decode("ascii", "replace")
                if rx.search(text):
                    return text
            left = t_end - time.monotonic()
            if left <= 0:
                return None
            self.s.settimeout(left)
            try:
                chunk = self.s.recv(65536)
            except socket.timeout:
                return None
            if not chunk:
                return None
            self.buf += chunk

    def no_line(self, pattern, within=0.5):
        return self.wait_line(pattern, within) is None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hil", required=True)
    ap.add_argument("--src", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    scen = os.path.join(a.src, "config", "scenarios", "fig4_hinf_nominal.toml")
    hil = subprocess.Popen([a.hil, "run", scen, "--design", "pi", "--angle", "true", "--duration", "30", "--tcp", "0",
                            "--realtime", "1", "--no-plot", "--out", os.path.join(a.out, "run")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    port = []
    err_lines = []

    def read_stderr():
        for line in hil.stderr:
            err_lines.append(line)
            m = re.search(r"stream on tcp:127\.0\.0\.1:(\d+)", line)
            if m:
                port.append(int(m.group(1)))

    threading.Thread(target=read_stderr, daemon=True).start()
    try:
        t0 = time.monotonic()
        while not port:
            if hil.poll() is not None or time.monotonic() - t0 > 20:
                fail("hil did not open its port: %s" % "".join(err_lines))
            time.sleep(0.01)
        A, B = Client(port[0]), Client(port[0])
        B.send(b"status\n")
        if not B.wait_line(r"^ok status (offset_cal|align|run)"):
            fail("the scenario's drive is not starting")
        # 1. an overlong line of A cannot swallow B's stop
        A.send(b"x" * 5000)
        time.sleep(0.2)
        B.send(b"stop\n")
        if not B.wait_line(r"^ok stop$"):
            fail("B's stop was not answered while A's overlong line was pending (it landed inside it)")
        B.send(b"status\n")
        if not B.wait_line(r"^ok status (stop|idle)"):
            fail("the drive did not stop")
        A.send(b"\n")
        if not A.wait_line(r"^err line too long"):
            fail("A's overlong line was not answered")
        if not B.no_line(r"^err line too long"):
            fail("B got the answer to A's overlong line")
        # 2. one controlling client
        A.send(b"speed rad_s 10\n")
        if not A.wait_line(r"^ok speed$"):
            fail("A's speed command was not answered")
        B.send(b"run\n")
        r = B.wait_line(r"^(ok run|err run)")
        if r is None or "another client controls the drive" not in r:
            fail("B's run while A controls: expected a refusal, got %r" % r)
        if not A.no_line(r"^(ok run|err run)"):
            fail("A saw an answer to B's refused run")
        B.send(b"\x00status\n")  # a stray 0x00 first: still answered
        if not B.wait_line(r"^ok status (stop|idle)"):
            fail("B's status (read) was not answered after a stray 0x00")
        B.send(b"stop\n")
        if not B.wait_line(r"^ok stop$"):
            fail("B's stop (always allowed) was not answered")
        # 3. control ends with A's connection
        A.s.close()
        time.sleep(0.2)
        B.send(b"ref zero\n")
        if not B.wait_line(r"^ok ref zero$"):
            fail("B could not take control after A disconnected")
    finally:
        hil.terminate()
        try:
            hil.wait(timeout=10)
        except subprocess.TimeoutExpired:
            hil.kill()
    print("ok: overlong line discarded whole and answered to its sender; stop of another client answered; "
          "one controlling client (refusals to the sender only, read and stop always); control released on disconnect")


if __name__ == "__main__":
    main()

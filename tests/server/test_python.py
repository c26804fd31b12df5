#!/usr/bin/env python3
"""The PyPI lcm package against softbreak-hub and softbreak-server (C, stock LCM): Python
clients subscribe by regex and trade messages through the hub, a C-encoded message decodes in
Python, and server/clients/press.py presses the block until it breaks, with its poses answered
by the server. Starts and stops its own hub and server (free loopback port, by PID); bounded.

usage: test_python.py HUB_BIN SERVER_BIN SCENE PRESS_PY TYPES_DIR RATE_HZ

RATE_HZ is the server's loop rate and the client's pose rate (1000; lower under the sanitizers).
"""
import json
import os
import select
import signal
import subprocess
import sys
import time

HUB, SERVER, SCENE, PRESS, TYPES, RATE = sys.argv[1:7]
sys.path.insert(0, TYPES)
import lcm  # noqa: E402
import softbreak  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def pump(lc, seconds, until=lambda: False):
    end = time.monotonic() + seconds
    while time.monotonic() < end and not until():
        fd = lc.fileno()
        if fd < 0:  # the hub is gone: LCM's handle_timeout would abort here
            raise RuntimeError("lost the hub")
        r, _, _ = select.select([fd], [], [], 0.01)
        if r:
            lc.handle()


procs = []


def start(argv):
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True)
    procs.append(p)
    return p


try:
    hub = start([HUB, "--port", "0", "--quiet"])
    line = hub.stdout.readline()
    port = int(line.rsplit(":", 1)[1])
    url = "tcpq://127.0.0.1:%d" % port
    print(line.strip())

    # Python to Python through the hub, with regex subscriptions on whole names.
    a, b = lcm.LCM(url), lcm.LCM(url)
    got = []
    b.subscribe("PY_.*", lambda ch, data: got.append((ch, data)))
    pump(b, 0.1)
    for ch in ("PY_1", "PY_LONG_NAME", "NOT_PY", "PY"):
        a.publish(ch, ch.encode())
    pump(b, 3, lambda: len(got) >= 2)
    pump(b, 0.1)
    check(sorted(c for c, _ in got) == ["PY_1", "PY_LONG_NAME"], "regex subscription through the hub")
    check(all(d == c.encode() for c, d in got), "payloads unchanged")

    # The C server (stock LCM C library) answers Python: its status decodes in Python.
    server = start([SERVER, "--scene", SCENE, "--lcm-url", url, "--rate", RATE])
    status = []
    b.subscribe("SOFTBREAK_STATUS", lambda ch, data: status.append(softbreak.server_status_t.decode(data)))
    pump(b, 10, lambda: len(status) > 0)
    check(len(status) > 0 and status[0].rate_hz == int(RATE),
          "server_status_t from C decodes in Python")
    check(len(status) > 0 and status[0].watchdog[0] in (0, 1)
          and len(status[0].passivity_energy) == status[0].num_tools,
          "per-tool arrays of server_status_t index in Python (watchdog, passivity_energy)")
    del a, b

    # The example device bridge, pressing until the block breaks.
    press = subprocess.run([sys.executable, PRESS, "--url", url, "--quiet", "--types", TYPES,
                            "--timeout", "10", "--rate", RATE], stdout=subprocess.PIPE, text=True, timeout=60)
    summary = json.loads(press.stdout.strip().splitlines()[-1])
    print(json.dumps(summary))
    check(press.returncode == 0 and summary["broke"], "press.py broke the block (exit 0)")
    check(summary["splits"] > 0 and summary["peak_force"] > 1.0, "force rose, then the block split")
    # A tick answers the latest pose only: most poses, not all, come back with their seq.
    check(summary["answered"] > 0.5 * summary["poses_sent"] and summary["answered"] > 20,
          "poses answered by forces with their seq")
    check(summary["rtt_us"]["p50"] > 0, "round trip measured")

    server.send_signal(signal.SIGTERM)
    out, _ = server.communicate(timeout=10)
    s = json.loads(out.strip().splitlines()[-1])
    check(server.returncode == 0, "server stopped cleanly on SIGTERM")
    check(s["poses_received"] == summary["poses_sent"], "every Python pose reached the C server")
    check(s["refused"]["malformed_pose"] == 0, "no pose from Python was malformed")

    # The server dies mid-stream (SIGKILL: no final zero force): the bridge zeroes the force.
    server = start([SERVER, "--scene", SCENE, "--lcm-url", url, "--rate", RATE])
    press = subprocess.Popen([sys.executable, PRESS, "--url", url, "--quiet", "--types", TYPES,
                              "--duration", "2.0", "--rate", RATE], stdout=subprocess.PIPE,
                             text=True)
    procs.append(press)
    time.sleep(1.2)
    server.kill()
    server.wait(timeout=5)
    out, _ = press.communicate(timeout=30)
    stale = json.loads(out.strip().splitlines()[-1])
    print(json.dumps(stale))
    check(stale["forces_received"] > 0 and stale["force_timeouts"] == 1
          and stale["last_force"] == 0, "press.py zeroed the force when the server went quiet")
finally:
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=5)

print("%d failure(s)" % len(failures))
sys.exit(1 if failures else 0)

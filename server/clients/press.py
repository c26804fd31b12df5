#!/usr/bin/env python3
"""press.py: a scripted haptic device for softbreak-server, with the PyPI lcm package.

The example to copy for a device bridge. At a fixed rate it sends the pose of tool 0 (a sphere
pressed straight down into the block) on SOFTBREAK_TOOL_POSE and reads the force the server
answers with on SOFTBREAK_TOOL_FORCE, matched to the pose by its sequence number, so it can
print the pose-to-force round trip. It stops once the block has broken (the force fell below
--give-way times its peak after splits began), or after --duration seconds when given.
Replace pose_at() by the device's reading and on_force() by writing the force to the device.

    python3 -m venv venv && venv/bin/pip install lcm==1.5.3
    softbreak-hub &
    softbreak-server --scene server/scenes/paper-sphere.json --lcm-url tcpq://127.0.0.1:7700 &
    PYTHONPATH=BUILD/lcmtypes/python venv/bin/python server/clients/press.py

The message classes come from lcm-gen (the build writes them to BUILD/lcmtypes/python; --types
DIR adds such a folder to the import path). The last line of stdout is a JSON summary. Exit
status: 0 when the block broke (or --duration ran out), 1 when it did not break within
--timeout, 2 on bad arguments or a missing package.
"""
import argparse
import json
import math
import os
import select
import signal
import socket
import sys
import time

SEND_RING = 4096  # send times by seq, for matching answers
FORCE_TIMEOUT = 0.1  # s, twice the server's default watchdog: zero the force after this long
# without one from the server
RECONNECT = 0.01  # s between attempts while the hub is away: forces return within ~10 ms of it


def hub_listening(url):
    """tcpq: does the hub accept a TCP connection now? (LCM prints on every failed attempt.)"""
    if not url.startswith("tcpq://"):
        return True
    host, _, port = url[7:].split("?")[0].rpartition(":")
    try:
        socket.create_connection((host or "127.0.0.1", int(port or 7700)), timeout=0.05).close()
        return True
    except OSError:
        return False


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--url", default="tcpq://127.0.0.1:7700",
                   help="LCM URL (default tcpq://127.0.0.1:7700, a softbreak-hub on this machine)")
    p.add_argument("--rate", type=float, default=1000, help="poses per second (1000)")
    p.add_argument("--start", type=float, nargs=3, default=[0.05, 0.05, 0.071],
                   metavar=("X", "Y", "Z"), help="first position, just above the block")
    p.add_argument("--speed", type=float, default=0.05, help="downward speed, m/s (0.05)")
    p.add_argument("--depth", type=float, default=0.031, help="travel before holding, m (0.031)")
    p.add_argument("--duration", type=float, default=0,
                   help="stream this long, pressing and lifting in cycles (0: press until broken)")
    p.add_argument("--timeout", type=float, default=10, help="give up after this long, s (10)")
    p.add_argument("--give-way", type=float, default=0.8,
                   help="broken when the force falls below this fraction of its peak (0.8)")
    p.add_argument("--source", type=int, default=os.getpid() & 0x7FFFFFFF,
                   help="this client's id in its poses, echoed in the forces (default: the pid)")
    p.add_argument("--types", help="folder holding the generated 'softbreak' Python package")
    p.add_argument("--quiet", action="store_true", help="print only the summary")
    a = p.parse_args()
    if not (1 <= a.rate <= 100000 and a.speed > 0 and a.depth > 0 and a.timeout > 0
            and a.duration >= 0 and 0 < a.give_way < 1):
        p.error("--rate must be in 1..100000, --speed, --depth, --timeout > 0, --give-way in "
                "(0, 1); got rate %g speed %g depth %g timeout %g give-way %g"
                % (a.rate, a.speed, a.depth, a.timeout, a.give_way))
    return a


def pose_at(a, t):
    """The scripted device: down at constant speed, then held; with --duration, in cycles."""
    travel = a.speed * t
    if a.duration > 0:
        hold = 0.5 * a.speed  # 0.5 s at the bottom and at the top
        u = math.fmod(t, 2 * a.depth / a.speed + 1.0) * a.speed
        travel = (u if u <= a.depth else a.depth if u <= a.depth + hold
                  else 2 * a.depth + hold - u if u <= 2 * a.depth + hold else 0)
    travel = min(travel, a.depth)
    return [a.start[0], a.start[1], a.start[2] - travel]


class Press:
    def __init__(self, a, lcm, types):
        self.a, self.lcm, self.t = a, lcm, types
        self.lc = None
        self.next_connect = 0.0
        self.sent_us = [0] * SEND_RING
        self.sent_seq = [-1] * SEND_RING
        self.rtt_us = []
        self.last_answered = -1
        self.forces = 0
        self.magnitude = self.peak = self.after_peak_min = 0.0
        self.contacts = 0
        self.state = 0
        self.splits = 0
        self.force_at = None  # monotonic time of the last force
        self.stale = False  # no force for FORCE_TIMEOUT s: rendering zero
        self.force_timeouts = 0
        self.refused = 0

    def connect(self):
        """(Re)connects. With tcpq a lost hub leaves fileno() at -1, and LCM's handle_timeout()
        would then abort, so the fd is checked here and the LCM object made again."""
        if not hub_listening(self.a.url):
            return None
        try:
            lc = self.lcm.LCM(self.a.url)
        except RuntimeError:  # no hub (yet)
            return None
        lc.subscribe("SOFTBREAK_TOOL_FORCE", self.on_force)
        lc.subscribe("SOFTBREAK_FRACTURE", self.on_fracture)
        if lc.fileno() < 0:
            return None
        if self.a.url.startswith("tcpq://"):
            # LCM leaves Nagle on: small poses would wait for the hub's delayed ACK (40 ms).
            # fromfd() works on a duplicate, so closing it leaves LCM's socket open.
            with socket.fromfd(lc.fileno(), socket.AF_INET, socket.SOCK_STREAM) as s:
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return lc

    def on_force(self, channel, data):
        m = self.t.tool_force_t.decode(data)
        if m.tool != 0:
            return
        if m.refusal != 0 and m.refused_source == self.a.source:
            self.refused += 1  # a pose of ours was refused (REFUSAL_* in m.refusal)
        now = int(time.monotonic() * 1e6)
        self.forces += 1
        self.force_at, self.stale = time.monotonic(), False
        self.force = list(m.force)
        self.magnitude = math.sqrt(sum(f * f for f in m.force))
        self.contacts, self.state = m.contacts, m.state
        if self.magnitude > self.peak:
            self.peak = self.after_peak_min = self.magnitude
        else:
            self.after_peak_min = min(self.after_peak_min, self.magnitude)
        # The first force that answers a pose of ours gives its round trip; later ones repeat it.
        if m.pose_source == self.a.source and m.pose_seq >= 0 and m.pose_seq != self.last_answered:
            self.last_answered = m.pose_seq
            slot = m.pose_seq % SEND_RING
            if self.sent_seq[slot] == m.pose_seq:
                self.rtt_us.append(now - self.sent_us[slot])

    def on_fracture(self, channel, data):
        self.splits += self.t.fracture_event_t.decode(data).splits

    def run(self):
        a = self.a
        stop = []
        signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
        signal.signal(signal.SIGINT, lambda *_: stop.append(1))
        period = 1.0 / a.rate
        self.lc = self.connect()  # before the clock starts: connecting takes milliseconds
        t0 = next_at = time.monotonic()
        last_print, seq, sent, broke = 0.0, 0, 0, False
        while not stop:
            t = time.monotonic() - t0
            if (t >= a.duration) if a.duration > 0 else (broke or t >= a.timeout):
                break
            if self.lc is None and time.monotonic() >= self.next_connect:
                self.lc = self.connect()
                if self.lc is None:
                    self.next_connect = time.monotonic() + RECONNECT
            p = self.t.tool_pose_t()
            p.utime = int(time.monotonic() * 1e6)  # our own clock: only we read it back
            p.seq = seq
            p.source = a.source
            p.tool = 0
            p.position = pose_at(a, t)
            p.orientation = [1.0, 0.0, 0.0, 0.0]
            if self.lc is not None:
                self.sent_us[seq % SEND_RING] = p.utime
                self.sent_seq[seq % SEND_RING] = seq
                self.lc.publish("SOFTBREAK_TOOL_POSE", p.encode())
                sent += 1
            seq += 1
            next_at += period
            if next_at < time.monotonic() - period:
                # Late by more than a period: skip ahead. A burst of catch-up poses would move
                # the tool in one tick as far as it went meanwhile.
                next_at = time.monotonic()
            # Read what arrives until the next deadline.
            while True:
                left = next_at - time.monotonic()
                if left <= 0 or stop:
                    break
                if self.lc is None or self.lc.fileno() < 0:
                    if self.lc is not None:
                        self.lc = None
                        self.next_connect = time.monotonic() + RECONNECT
                        print("press.py: connection lost; reconnecting", file=sys.stderr)
                    time.sleep(left)
                    break
                readable, _, _ = select.select([self.lc.fileno()], [], [], left)
                if readable:
                    self.lc.handle()
            # A device bridge renders self.force here. If the server has gone quiet (crashed, the
            # hub down), the last force must not stay on the motor: after FORCE_TIMEOUT without
            # one, render zero until forces come again.
            if (self.force_at is not None and not self.stale
                    and time.monotonic() - self.force_at > FORCE_TIMEOUT):
                self.stale, self.force, self.magnitude = True, [0.0, 0.0, 0.0], 0.0
                self.force_timeouts += 1
                print("press.py: no force for %d ms: rendering zero" % (FORCE_TIMEOUT * 1000),
                      file=sys.stderr)
            if self.splits > 0 and self.peak > 0 and self.after_peak_min < a.give_way * self.peak:
                broke = True
            if not a.quiet and time.monotonic() - last_print > 0.1:
                last_print = time.monotonic()
                print("t %.2f s  z %.4f m  force %.3f N  contacts %d  splits %d  rtt %.0f us%s"
                      % (t, p.position[2], self.magnitude, self.contacts, self.splits,
                         self.rtt_us[-1] if self.rtt_us else 0,
                         "  (watchdog)" if self.state == 1 else ""), flush=True)
        r = sorted(self.rtt_us)

        def q(f):
            return float(r[min(len(r) - 1, max(0, math.ceil(f * len(r)) - 1))]) if r else 0.0
        print(json.dumps({
            "client": "press.py", "url": a.url, "poses_sent": sent, "forces_received": self.forces,
            "answered": len(r), "rtt_us": {"p50": q(0.5), "p99": q(0.99), "max": q(1.0)},
            "peak_force": self.peak, "min_force_after_peak": self.after_peak_min,
            "last_force": self.magnitude, "splits": self.splits, "broke": broke,
            "force_timeouts": self.force_timeouts, "refused": self.refused}), flush=True)
        return 0 if a.duration > 0 or broke else 1


def main():
    a = parse_args()
    if a.types:
        sys.path.insert(0, os.path.abspath(a.types))
    try:
        import lcm
    except ImportError:
        print("press.py: the lcm package is missing: pip install lcm==1.5.3", file=sys.stderr)
        return 2
    try:
        import softbreak as types
    except ImportError:
        print("press.py: the generated 'softbreak' LCM types are not on the path: set PYTHONPATH "
              "or --types to BUILD/lcmtypes/python", file=sys.stderr)
        return 2
    return Press(a, lcm, types).run()


if __name__ == "__main__":
    sys.exit(main())

"""Play a bag back onto its topics: ``ros2 run gimbal_analysis bag_player BAG [options]``.

The counterpart of ``ros2 bag play`` for rosbag2 bags (MCAP or sqlite3) of standard message
types, which ``ros2 bag`` is not installable from the package registries to do. It publishes
the recorded serialized messages unchanged (no deserialization), each at its recorded time
(the bag's log time, scaled by ``--rate``), with the QoS profile its publishers offered when
it was recorded (the bag's ``offered_qos_profiles``; reliable, volatile, keep last
:data:`DEFAULT_DEPTH` where the bag has none or no depth). It exits once every reader has
acknowledged every message.

Options: ``--rate R``; ``--clock [HZ]`` publishes ``/clock`` from the bag's time (default
100 Hz) so that ``use_sim_time`` nodes follow it (the bag's own ``/clock`` is then not
played); ``--topics T ...`` / ``--exclude T ...``; ``--start-offset S`` and ``--duration S``
(bag seconds from its start); ``--loop``; ``--remap OLD:=NEW``; ``--start-paused``. Services
(``std_srvs/Trigger``): ``~/pause``, ``~/resume``, ``~/step`` (one message, while paused).
``--wait-for-subscribers N`` starts once every played topic has N matched readers (the start
gate of :mod:`gimbal_ros.start_gate`). ``--delay S`` (default 0, as ``ros2 bag play``'s) waits
S seconds more before the first message of each pass, counted from the start of the pass (the
bag's reading ahead included): the gate sees each writer matched to its readers, but a reader
can match the writer back later, when its participant learns of the player's, and a reliable
writer then repairs what that reader missed in one burst: every message arrives, the first
ones late (round trips under a CPU hog at SCHED_FIFO: the first 80-95 ms of the bag received
at once in 3 runs of 34; ``tests/test_bag_player.py`` plays with ``--delay 0.5``).
``--spin-us US`` (default 300): the player sleeps until ``US`` microseconds before each
message's time and busy-waits the rest, because a sleeping thread on these 2-core VMs wakes up
to 2-3 ms late (a bare Python sleep loop at 3 kHz: p99 2.16 ms late; with the 300 us spin: 0.42
ms); it costs the CPU of the spinning, about a third of a core for the stack's 1 kHz streams; 0
sleeps only. Each turn of the busy-wait yields the core (``sched_yield``) to any other runnable
thread there (the middleware's, the recorder's): the round trip's p99 0.51-0.71 ms against
0.91-1.06 ms with a plain spin, interleaved pairs of runs (``scripts/bench_replay.sh``). Once
the messages are read ahead, the heap is frozen out of the garbage collector's reach
(:func:`gimbal_ros.runtime.freeze_heap`), as the nodes' is: a collection of the oldest
generation scans all of it with the GIL held (23-35 ms each, seen while the messages were read
ahead); the collections while playing are printed at the end (a 10 s bag: 4-7 of the youngest
generation, none of the oldest). A progress line on a terminal. Exit code 0 once played
(``--loop``: on Ctrl-C).

``--rt-priority N`` (0: the default scheduler) puts every thread of the player under
SCHED_FIFO ``N``, as the nodes' ``realtime_priority`` does (needs CAP_SYS_NICE or an rtprio
limit, else a warning and the default scheduler). Against a CPU hog the default scheduler
wakes the player late: round-trip p99 1.05-1.31 ms, against 0.20-0.41 ms with the player and
the recorder (``realtime_priority``) at SCHED_FIFO 20, four runs each, interleaved
(``scripts/bench_replay.sh --under-load 1 [--rt-priority 20]``).

``--sched-slice-us US`` (0: the kernel's, 1.4 ms on two cores) asks the fair scheduler for a
slice of ``US`` on every thread of the player instead, with no privilege (Linux >= 6.12,
:func:`gimbal_ros.runtime.apply_sched_slice`): a thread that wakes with a shorter slice than
the running one preempts it. With the player and the recorder (``sched_slice_us``) at 100 us
against a CPU hog, the round trip's p99 was 0.93-2.07 ms (median 1.34 ms, 9 runs) against
1.46-3.08 ms (median 1.95 ms) at the kernel's slice, interleaved in the same minutes; the
player's alone at 100 us made no difference (1.23-3.01 ms against 1.30-2.36 ms). Shorter,
not under 1 ms: under a hog only a real-time priority holds that.
"""
from __future__ import annotations

import argparse
import os
import queue
import sys
import threading
import time
from pathlib import Path

from gimbal_ros.diagnostics import RollingStats
from gimbal_ros.messages import message_class
from gimbal_ros.gc_pauses import GcPauses
from gimbal_ros.runtime import freeze_heap, steady_clock

#: QoS depth where the bag has none (discovery does not carry it): 10 s of a 1 kHz stream, so
#: that a reader that falls behind for a moment (a recorder on a loaded core) loses nothing.
DEFAULT_DEPTH = 10_000
#: At the end, the longest wait for the readers to acknowledge every message (s).
ACK_TIMEOUT_S = 60.0
#: Messages read ahead of the playback (a whole short bag; about 20 s of the stack's streams).
READ_AHEAD = 200_000
#: The default busy-wait before each message's time (us; see the module docstring).
DEFAULT_SPIN_US = 300.0
#: The player's threads' scheduling slice (us; 0: the kernel's, 1.4 ms on two cores).
DEFAULT_SLICE_US = 0.0
#: Called in each turn of the busy-wait: ``sched_yield`` where the OS has it (module docstring).
yield_cpu = getattr(os, 'sched_yield', lambda: None)


class PlayerError(ValueError):
    """A bag or an option the player cannot use (the message says why)."""


def parse_args(argv):
    """The player's options from ``argv`` (no ROS args)."""
    ap = argparse.ArgumentParser(prog='bag_player', description=__doc__.splitlines()[0])
    ap.add_argument('bag', help='rosbag2 folder')
    ap.add_argument('--rate', type=float, default=1.0, help='playback rate (default 1)')
    ap.add_argument('--clock', nargs='?', const=100.0, type=float, default=None, metavar='HZ',
                    help='publish /clock from the bag time at HZ (default 100)')
    ap.add_argument('--topics', nargs='+', default=None, help='play only these topics')
    ap.add_argument('--exclude', nargs='+', default=[], help='do not play these topics')
    ap.add_argument('--start-offset', type=float, default=0.0, help='bag seconds to skip')
    ap.add_argument('--duration', type=float, default=None, help='bag seconds to play')
    ap.add_argument('--loop', action='store_true', help='start again at the end')
    ap.add_argument('--delay', type=float, default=0.0, metavar='S',
                    help='wait S seconds (wall) before the first message of each pass, so '
                         'that the readers have matched the writers back (default 0)')
    ap.add_argument('--spin-us', type=float, default=DEFAULT_SPIN_US, metavar='US',
                    help='busy-wait this long before each message instead of sleeping '
                         f'(default {DEFAULT_SPIN_US:g} us; 0: sleep only)')
    ap.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                    help='publish topic OLD as NEW (repeatable)')
    ap.add_argument('--start-paused', action='store_true',
                    help='wait for ~/resume (or ~/step) before the first message')
    ap.add_argument('--rt-priority', type=int, default=0, metavar='N',
                    help='SCHED_FIFO priority 1-98 of every thread of the player (0: the '
                         'default scheduler)')
    ap.add_argument('--sched-slice-us', type=float, default=DEFAULT_SLICE_US, metavar='US',
                    help='scheduling slice (us) of every thread of the player at the default '
                         "scheduler (0, the default: the kernel's; 100 is the shortest Linux "
                         'takes, less is raised to it)')
    ap.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                    help='start once every played topic has N matched subscriptions (a '
                         'message published before a reader is matched never reaches it)')
    args = ap.parse_args(argv)
    if not args.rate > 0:
        ap.error('--rate must be > 0')
    if args.clock is not None and not args.clock > 0:
        ap.error('--clock HZ must be > 0')
    if args.start_offset < 0 or (args.duration is not None and args.duration <= 0):
        ap.error('--start-offset must be >= 0 and --duration > 0')
    if not 0.0 <= args.delay <= 3600.0:
        ap.error('--delay must be in [0, 3600]')
    if not 0.0 <= args.spin_us <= 1e5:
        ap.error('--spin-us must be in [0, 100000]')
    if not 0 <= args.rt_priority <= 98:
        ap.error('--rt-priority must be in [0, 98]')
    if not 0.0 <= args.sched_slice_us <= 1e5:
        ap.error('--sched-slice-us must be in [0, 100000]')
    remaps = {}
    for item in args.remap:
        old, sep, new = item.partition(':=')
        if not sep or not old.startswith('/') or not new.startswith('/'):
            ap.error(f'--remap {item!r}: expected /old:=/new')
        remaps[old] = new
    args.remaps = remaps
    return args


def qos_of(offered):
    """An rclpy ``QoSProfile`` from a bag connection's offered profiles (rosbags ``Qos``; the
    first): its reliability, durability, liveliness and durations; the depth where it was
    recorded (discovery does not carry it), else :data:`DEFAULT_DEPTH`, as where the bag has
    no profile."""
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)
    if not offered:
        return QoSProfile(depth=DEFAULT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    q = offered[0]
    history = HistoryPolicy(_value(q.history))
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history = HistoryPolicy.KEEP_LAST
    reliability = ReliabilityPolicy(_value(q.reliability))
    if reliability not in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
        reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy(_value(q.durability))
    if durability not in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
        durability = DurabilityPolicy.VOLATILE
    # DDS discovery does not carry the history depth (recorded as 0): the default then.
    depth = int(q.depth) if int(q.depth) > 0 else DEFAULT_DEPTH
    profile = QoSProfile(history=history, depth=depth, reliability=reliability,
                         durability=durability)
    liveliness = LivelinessPolicy(_value(q.liveliness))
    if liveliness in (LivelinessPolicy.AUTOMATIC, LivelinessPolicy.MANUAL_BY_TOPIC):
        profile.liveliness = liveliness
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        t = getattr(q, name)
        ns = t.sec * 1_000_000_000 + t.nsec
        if 0 < ns < 2 ** 62:  # 0 and "infinite" stay the default
            setattr(profile, name, Duration(nanoseconds=ns))
    return profile


def _value(policy) -> int:
    """The rmw number of a rosbags QoS policy (an Enum) or of a plain int."""
    return int(getattr(policy, 'value', policy))


class BagPlayer:
    """The playback of one bag through an rclpy ``node`` (publishers, services, clock)."""

    def __init__(self, node, args):
        from rosbags.highlevel import AnyReader
        from rosgraph_msgs.msg import Clock
        from std_srvs.srv import Trigger
        self.node, self.args = node, args
        path = Path(args.bag)
        if not (path / 'metadata.yaml').is_file():
            raise PlayerError(f'{path}: not a rosbag2 folder (no metadata.yaml)')
        self.reader = AnyReader([path])
        self.reader.open()
        conns = list(self.reader.connections)
        topics = {c.topic for c in conns}
        if args.topics is not None:
            missing = sorted(set(args.topics) - topics)
            if missing:
                raise PlayerError(f'--topics {missing}: not in the bag (it has {sorted(topics)})')
        excluded = set(args.exclude) | ({'/clock'} if args.clock else set())
        self.conns = [c for c in conns if (args.topics is None or c.topic in args.topics)
                      and c.topic not in excluded]
        if not self.conns:
            raise PlayerError('nothing to play (every topic filtered out)')
        self.publishers = {}
        skipped = []
        for c in self.conns:
            if c.topic in self.publishers:
                continue
            try:
                cls = message_class(c.msgtype)
            except (ImportError, AttributeError, ValueError):
                if args.topics is not None:
                    raise PlayerError(f'{c.topic}: message type {c.msgtype} is not installed') \
                        from None
                skipped.append(f'{c.topic} ({c.msgtype})')
                continue
            offered = getattr(c.ext, 'offered_qos_profiles', None) or []
            self.publishers[c.topic] = node.create_publisher(
                cls, args.remaps.get(c.topic, c.topic), qos_of(offered))
        if skipped:
            node.get_logger().warning('not played, message type not installed: '
                                      + ', '.join(skipped))
        self.conns = [c for c in self.conns if c.topic in self.publishers]
        if not self.conns:
            raise PlayerError('nothing to play (no topic with an installed message type)')
        self.t0_ns = self.reader.start_time + int(args.start_offset * 1e9)
        self.t_end_ns = (self.reader.end_time if args.duration is None else
                         min(self.reader.end_time, self.t0_ns + int(args.duration * 1e9)))
        self.played = {t: 0 for t in self.publishers}
        self.lateness = RollingStats(1_000_000)  # publish time after the message's time (s)
        self.span = [None, None, None, None]  # first/last publish (wall s), their bag times (ns)
        self.gc_pauses = None  # the collections during the playback (once it starts)
        self.frozen_objects = 0
        self.paused = threading.Event()
        if args.start_paused:
            self.paused.set()
        self.step_requests = 0
        self.lock = threading.Condition()
        self.bag_now_ns = self.t0_ns
        self.done = threading.Event()
        node.create_service(Trigger, '~/pause', self._srv(self._pause))
        node.create_service(Trigger, '~/resume', self._srv(self._resume))
        node.create_service(Trigger, '~/step', self._srv(self._step))
        self.clock_pub = None
        if args.clock:
            self.clock_pub = node.create_publisher(Clock, '/clock', 10)
            self.clock_msg = Clock()
            node.create_timer(1.0 / args.clock, self._publish_clock, clock=steady_clock())
        self.tty = sys.stderr.isatty()
        self.thread = threading.Thread(target=self._play, daemon=True)

    # ------------------------------------------------------------------ services
    @staticmethod
    def _srv(fn):
        def handler(request, response):
            response.success, response.message = fn()
            return response
        return handler

    def _pause(self):
        self.paused.set()
        return True, f'paused at bag time {self._bag_s():.3f} s'

    def _resume(self):
        with self.lock:
            self.paused.clear()
            self.lock.notify_all()
        return True, f'resumed at bag time {self._bag_s():.3f} s'

    def _step(self):
        if not self.paused.is_set():
            return False, 'not paused: ~/pause first'
        with self.lock:
            self.step_requests += 1
            self.lock.notify_all()
        return True, 'one message'

    def _bag_s(self) -> float:
        return (self.bag_now_ns - self.reader.start_time) * 1e-9

    def _publish_clock(self) -> None:
        ns = self.bag_now_ns
        self.clock_msg.clock.sec, self.clock_msg.clock.nanosec = divmod(ns, 1_000_000_000)
        self.clock_pub.publish(self.clock_msg)

    # ------------------------------------------------------------------ playback
    def start(self) -> None:
        """Start the reading thread."""
        self.thread.start()

    def _play(self) -> None:
        try:
            while True:
                self._play_once()
                if not self.args.loop or self.done.is_set():
                    break
        finally:
            if self.tty:
                print(file=sys.stderr)
            self.done.set()

    def _read_ahead(self, out: 'queue.Queue') -> None:
        """Reader thread: the messages of the played range into ``out`` (None at the end).
        Parsing an MCAP chunk takes tens of ms in Python: done here, ahead of the schedule."""
        try:
            for conn, t_ns, raw in self.reader.messages(connections=self.conns,
                                                        start=self.t0_ns,
                                                        stop=self.t_end_ns + 1):
                if self.done.is_set():
                    return
                out.put((conn.topic, t_ns, bytes(raw)))
        finally:
            out.put(None)

    def _messages(self):
        """The played range, read ahead by :meth:`_read_ahead`; playback starts once
        ``READ_AHEAD`` messages (or the whole range) are in and ``--delay`` has passed since
        this call (the start of the pass)."""
        first_due = time.monotonic() + self.args.delay
        ahead: queue.Queue = queue.Queue(maxsize=READ_AHEAD)
        reader = threading.Thread(target=self._read_ahead, args=(ahead,), daemon=True)
        reader.start()
        while not ahead.full() and reader.is_alive() and not self.done.is_set():
            time.sleep(0.01)
        # The heap now (rclpy, rosbags, numpy; the messages read ahead) lives through the
        # playback: out of the collector's reach, so that no collection of it stalls the
        # schedule (module docstring).
        self.frozen_objects = freeze_heap()
        if self.gc_pauses is None:
            self.gc_pauses = GcPauses().install()
        if self.done.wait(max(first_due - time.monotonic(), 0.0)):
            return
        while True:
            item = ahead.get()
            if item is None:
                return
            yield item

    def _play_once(self) -> None:
        rate = self.args.rate
        spin = self.args.spin_us * 1e-6
        wall0, bag0 = None, self.t0_ns
        total = max(self.t_end_ns - self.t0_ns, 1)
        next_progress = 0.0
        for topic, t_ns, raw in self._messages():
            if self.done.is_set():
                return
            if self.paused.is_set():
                with self.lock:
                    while self.paused.is_set() and not self.step_requests and \
                            not self.done.is_set():
                        self.lock.wait(0.1)
                    stepping = self.paused.is_set() and self.step_requests > 0
                    if stepping:
                        self.step_requests -= 1
                wall0 = None  # re-anchor the schedule after a pause or a step
            if wall0 is None:
                wall0, bag0 = time.perf_counter(), t_ns
            due = wall0 + (t_ns - bag0) * 1e-9 / rate
            delay = due - time.perf_counter()
            if delay > 0 and not self.paused.is_set():
                if delay > spin:
                    time.sleep(delay - spin)
                while time.perf_counter() < due:  # the last spin_us: no wake-up latency
                    yield_cpu()  # but the other runnable threads of this core go first
            self.bag_now_ns = t_ns
            self.publishers[topic].publish(raw)
            now = time.perf_counter()
            self.lateness.add(now - due)
            if self.span[0] is None:
                self.span[0], self.span[2] = now, t_ns
            self.span[1], self.span[3] = now, t_ns
            self.played[topic] += 1
            if self.tty and time.monotonic() >= next_progress:
                next_progress = time.monotonic() + 0.2
                done = (t_ns - self.t0_ns) / total
                paused = '  paused' if self.paused.is_set() else ''
                print(f'\r[bag_player] {self._bag_s():8.3f} s  [{"#" * int(20 * done):<20s}] '
                      f'{100 * done:3.0f} %  x{rate:g}{paused}',
                      end='', file=sys.stderr, flush=True)

    def close(self) -> None:
        """Stop playing: end and join the reading thread, close the bag."""
        self.done.set()
        with self.lock:
            self.lock.notify_all()
        if self.thread.is_alive():
            self.thread.join(timeout=2.0)
        self.reader.close()


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_analysis bag_player``; returns the exit status."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv if argv is None else ['bag_player', *argv])
    args = parse_args(remove_ros_args(argv)[1:])
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    # The reader thread parses the bag in Python: hand the GIL over every 0.5 ms (default 5),
    # so that it never holds the publishing thread past a message's time.
    sys.setswitchinterval(5e-4)
    rclpy.init(args=argv)
    node = Node('bag_player')
    try:
        player = BagPlayer(node, args)
    except PlayerError as exc:
        print(f'bag_player: {exc}', file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    from gimbal_ros.runtime import apply_scheduling, executor_from_env
    from gimbal_ros.start_gate import StartGate
    # Before the reading and playing threads start: they inherit the policy and the slice.
    apply_scheduling(node, args.rt_priority, args.sched_slice_us, realtime=True)
    executor = executor_from_env()()
    executor.add_node(node)
    StartGate(node, [(pub, args.wait_for_subscribers) for pub in player.publishers.values()],
              player.start)
    try:
        while rclpy.ok() and not player.done.is_set():
            executor.spin_once(timeout_sec=0.05)
        # Let the last messages reach every reader before the writers go (reliable writers
        # resend to slow readers; a destroyed writer drops what is unacknowledged).
        deadline = time.monotonic() + ACK_TIMEOUT_S
        for pub in player.publishers.values():
            while rclpy.ok() and not pub.wait_for_all_acked(Duration(seconds=0.5)):
                if time.monotonic() > deadline:
                    node.get_logger().warning(f'{pub.topic_name}: not every message was '
                                              f'acknowledged within {ACK_TIMEOUT_S} s')
                    break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        player.close()
        played = ' '.join(f'{t}={n}' for t, n in sorted(player.played.items()))
        print(f'[bag_player] published: {played}', file=sys.stderr, flush=True)
        if len(player.lateness):
            p50, p99, p100 = player.lateness.percentiles(50, 99, 100)
            print(f'[bag_player] publish time after the recorded time (at --rate): p50 '
                  f'{p50 * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms, max {p100 * 1e3:.3f} ms',
                  file=sys.stderr, flush=True)
        g = player.gc_pauses
        if g is not None:
            print(f'[bag_player] garbage collections while playing (gen 0/1/2): '
                  f'{"/".join(map(str, g.collections))}, longest {g.max_s * 1e3:.3f} ms, '
                  f'{g.long_pauses} of >= {g.long_pause_s * 1e3:g} ms; '
                  f'{player.frozen_objects} objects frozen before', file=sys.stderr, flush=True)
        w0, w1, b0, b1 = player.span
        if w0 is not None and w1 > w0:
            print(f'[bag_player] played {(b1 - b0) * 1e-9:.3f} s of the bag in {w1 - w0:.3f} s '
                  f'(x{(b1 - b0) * 1e-9 / (w1 - w0):.3f})', file=sys.stderr, flush=True)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

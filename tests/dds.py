"""Helpers for tests that start real nodes over DDS (localhost only, private domain)."""
from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import tempfile
import threading
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gimbal_ros.runtime import executor_from_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INSTALL = os.path.join(ROOT, 'ros2_ws', 'install')
#: Test probes: reliable with a deep reader queue. A probe is not part of the loop, so in
#: lockstep nothing waits for it; with depth 10 a probe whose thread was starved for 80 ms on a
#: loaded machine lost 82 joint states (KEEP_LAST overwrites what it has not taken).
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s), from /proc (the benchmarks' CPU figures)."""
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def pids_with(marker: str) -> list[int]:
    """Every process (but this one) whose environment carries ``marker``."""
    found = []
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            if int(pid) != os.getpid() and \
                    marker.encode() in open(f'/proc/{pid}/environ', 'rb').read():
                found.append(int(pid))
        except OSError:
            pass
    return found


def commands_with(marker: str) -> list[tuple[int, str]]:
    """``(pid, command line)`` of every process whose environment carries ``marker``."""
    found = []
    for pid in pids_with(marker):
        try:
            found.append((pid, open(f'/proc/{pid}/cmdline', 'rb').read().replace(b'\0', b' ')
                          .decode(errors='replace')))
        except OSError:
            pass
    return found


def processes_with(marker: str) -> list[str]:
    """Command lines of every process whose environment carries ``marker``."""
    return [cmd for _, cmd in commands_with(marker)]


def fifo_permitted() -> bool:
    """Whether this process may run a program at SCHED_FIFO (``chrt -f 1``)."""
    return subprocess.run(['chrt', '-f', '1', 'true'], capture_output=True).returncode == 0


def thread_policies(pid: int) -> set:
    """The scheduling policies of the threads of process ``pid``."""
    return {os.sched_getscheduler(int(tid)) for tid in os.listdir(f'/proc/{pid}/task')}


def thread_slices(pid: int) -> set:
    """The fair-scheduler slices (ns) of the threads of process ``pid``
    (:func:`gimbal_ros.runtime.thread_slice_ns`)."""
    from gimbal_ros.runtime import thread_slice_ns
    return {thread_slice_ns(int(tid)) for tid in os.listdir(f'/proc/{pid}/task')}


def executable(pkg: str, exe: str) -> str:
    path = os.path.join(INSTALL, pkg, 'lib', pkg, exe)
    if not os.path.exists(path):
        raise FileNotFoundError(f'{path} missing: run scripts/bootstrap.sh (colcon build)')
    return path


def _fmt(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_fmt(v) for v in value) + ']'
    return str(value)


#: Where a :class:`NodeProcess` writes its node's output by default: ``$GIMBAL_NODE_LOG_DIR``
#: (conftest.py sets it to a directory of pytest's, which keeps its last three runs), else (a
#: benchmark) a temporary directory removed at exit. Nothing is left to pile up in /tmp.
LOG_DIR: str | None = None


def _log_dir() -> str:
    global LOG_DIR
    if LOG_DIR is None:
        LOG_DIR = os.environ.get('GIMBAL_NODE_LOG_DIR')
    if not LOG_DIR:
        LOG_DIR = tempfile.mkdtemp(prefix='gimbal-node-logs-')
        atexit.register(shutil.rmtree, LOG_DIR, True)
    return LOG_DIR


#: Every NodeProcess started; conftest.py stops those a test left running (a test that fails
#: between starting nodes and stopping them must not leave a node on the domain for the next).
STARTED: list = []


class NodeProcess:
    """A node started as its installed executable (what ``ros2 run`` runs)."""

    def __init__(self, pkg, exe, params=None, params_file=None, log_dir=None, env=None,
                 prefix=()):
        STARTED.append(self)
        args = [*prefix, executable(pkg, exe), '--ros-args']
        if params_file:
            args += ['--params-file', params_file]
        for k, v in (params or {}).items():
            args += ['-p', f'{k}:={_fmt(v)}']
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', **(env or {}))
        self.log_path = os.path.join(log_dir or _log_dir(),
                                     f'{exe}-{os.getpid()}-{time.time_ns()}.log')
        self.log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        if not self.log.closed:
            self.log.flush()
        with open(self.log_path) as fh:
            return fh.read()

    def stop(self, timeout=5.0) -> int:
        if self.alive():
            self.proc.send_signal(2)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode


class PacedSource:
    """A test-side source (a fake plant or gimbal): :meth:`tick` every ``period_s`` of wall
    time in a background thread, from :meth:`start` until :meth:`stop`."""

    def __init__(self, period_s: float):
        self.period_s = period_s
        self.running = False
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def tick(self) -> None:
        raise NotImplementedError

    def start(self) -> None:
        self.running = True
        self.thread.start()

    def _loop(self):
        while self.running:
            self.tick()
            time.sleep(self.period_s)

    def stop(self) -> None:
        self.running = False
        self.thread.join(1.0)


class Probe:
    """A test-side node spinning in a background thread."""

    def __init__(self, name='probe'):
        if not rclpy.ok():
            rclpy.init()
        self.node = Node(name)
        self.executor = executor_from_env()()
        self.executor.add_node(self.node)
        self._run = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self._run:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for(self, predicate, timeout=20.0, what='condition') -> None:
        t0 = time.monotonic()
        while not predicate():
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
            time.sleep(0.005)

    def close(self):
        """Stop spinning and really destroy the node's endpoints. The executor must be shut
        down too: while it lives it holds the subscriptions, and their DDS readers then stay
        matched (``_NODE_NAME_UNKNOWN_`` in the graph) for the rest of the pytest process. Such
        leftover readers on the joint states, torques and controller state were seen, under
        load, to go with a recorder in a later test never receiving those three topics."""
        self._run = False
        self.thread.join(2.0)
        self.executor.remove_node(self.node)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()

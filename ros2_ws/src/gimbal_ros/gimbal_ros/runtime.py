"""Process entry point shared by the nodes: init, spin, clean shutdown on SIGINT/SIGTERM."""
from __future__ import annotations

import ctypes
import faulthandler
import functools
import gc
import os
import platform
import signal
import sys
import threading
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from gimbal_ros.accounting import format_published
from gimbal_ros.gc_pauses import process_gc_pauses


EXECUTORS = ('events', 'single_threaded')
#: Seconds the executor runs callbacks between two looks at the stop flag.
SPIN_SLICE_S = 0.1
#: Seconds of a stuck ``destroy_node()`` after which every thread's stack goes to stderr.
DESTROY_DIAGNOSE_AFTER_S = 5.0


def steady_clock() -> Clock:
    """A steady (monotonic wall) clock for a node's supervision timers: timers on sim time
    stall whenever ``/clock`` does, and were seen to block shutdown on SIGTERM."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def apply_realtime_priority(node, priority: int, realtime: bool) -> bool:
    """Put every thread of this process under SCHED_FIFO ``priority`` (threads started later
    inherit it), as ``chrt -f`` would at start. Returns whether it did; logs why not."""
    if priority <= 0:
        return False
    log = node.get_logger()
    if not realtime:
        log.info(f'realtime_priority {priority} ignored: the node runs on sim time')
        return False
    tids = [int(t) for t in os.listdir('/proc/self/task')]
    try:
        for tid in tids:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, ProcessLookupError) as exc:
        log.warning(f'realtime_priority {priority}: SCHED_FIFO not permitted ({exc}); running '
                    'at the default scheduler (needs CAP_SYS_NICE or an rtprio limit)')
        return False
    log.info(f'SCHED_FIFO priority {priority} on all {len(tids)} threads')
    return True


class _SchedAttr(ctypes.Structure):
    """Linux's ``struct sched_attr`` (``include/uapi/linux/sched/types.h``, version 1)."""

    _fields_ = [('size', ctypes.c_uint32), ('sched_policy', ctypes.c_uint32),
                ('sched_flags', ctypes.c_uint64), ('sched_nice', ctypes.c_int32),
                ('sched_priority', ctypes.c_uint32), ('sched_runtime', ctypes.c_uint64),
                ('sched_deadline', ctypes.c_uint64), ('sched_period', ctypes.c_uint64),
                ('sched_util_min', ctypes.c_uint32), ('sched_util_max', ctypes.c_uint32)]


#: ``(sched_setattr, sched_getattr)`` system call numbers by machine.
_SCHED_ATTR_SYSCALLS = {'x86_64': (314, 315), 'aarch64': (274, 275)}
#: The custom slices the kernel accepts (ns); it clamps a request to them.
SLICE_RANGE_NS = (100_000, 100_000_000)


@functools.lru_cache(maxsize=1)
def _sched_attr_calls():
    """``(libc, sched_setattr number, sched_getattr number)``, or None off Linux x86_64/aarch64."""
    calls = _SCHED_ATTR_SYSCALLS.get(platform.machine())
    if calls is None or not sys.platform.startswith('linux'):
        return None
    return ctypes.CDLL(None, use_errno=True), *calls


def thread_slice_ns(tid: int) -> int | None:
    """The scheduling slice (ns) of thread ``tid`` under the fair scheduler: the kernel's
    default or a custom one (:func:`apply_sched_slice`). None where the kernel does not say
    (no ``sched_getattr``, a thread under a real-time policy, a kernel before Linux 6.12, which
    reports 0, or a thread that has ended)."""
    calls = _sched_attr_calls()
    if calls is None:
        return None
    libc, _, get = calls
    attr = _SchedAttr()
    if libc.syscall(get, tid, ctypes.byref(attr), ctypes.sizeof(attr), 0) != 0:
        return None
    if attr.sched_policy not in (os.SCHED_OTHER, os.SCHED_BATCH) or attr.sched_runtime == 0:
        return None
    return attr.sched_runtime


def apply_sched_slice(node, slice_us: float) -> bool:
    """Ask for a scheduling slice of ``slice_us`` on every thread of this process (threads
    started later inherit it). Returns whether the kernel took it; logs why not.

    The policy stays SCHED_OTHER, the nice value stays: no privilege is needed. Since Linux
    6.12 the fair scheduler (EEVDF) takes ``sched_attr.sched_runtime`` as the task's slice
    (0.1-100 ms, a request outside is clamped; the default is 0.7 ms times ``1 + log2(cores)``,
    1.4 ms on two), and a task that wakes with a shorter slice than the running one's
    preempts it at once, instead of waiting out that slice. The task gets no more CPU than
    before, only earlier turns. Measured on the bag round trip against a CPU hog (player and
    recorder at 100 us against the kernel's slice: :mod:`gimbal_analysis.bag_player`). A thread
    under a real-time policy (``realtime_priority``) is left as it is; ``slice_us`` 0 does
    nothing (the kernel's default stays).
    """
    if slice_us <= 0:
        return False
    log = node.get_logger()
    calls = _sched_attr_calls()
    if calls is None:
        log.warning(f'sched_slice_us {slice_us:g}: no sched_setattr on {platform.machine()}; '
                    'the kernel\'s default slice stays')
        return False
    libc, set_call, get_call = calls
    want_ns = int(min(max(slice_us * 1e3, SLICE_RANGE_NS[0]), SLICE_RANGE_NS[1]))
    tids = [int(t) for t in os.listdir('/proc/self/task')]
    done = 0
    for tid in tids:
        attr = _SchedAttr()
        if libc.syscall(get_call, tid, ctypes.byref(attr), ctypes.sizeof(attr), 0) != 0:
            continue  # the thread has ended since the listing
        if attr.sched_policy not in (os.SCHED_OTHER, os.SCHED_BATCH):
            continue
        attr.size, attr.sched_flags, attr.sched_runtime = ctypes.sizeof(attr), 0, want_ns
        if libc.syscall(set_call, tid, ctypes.byref(attr), 0) != 0:
            log.warning(f'sched_slice_us {slice_us:g}: sched_setattr failed '
                        f'({os.strerror(ctypes.get_errno())}); the kernel\'s default slice '
                        'stays')
            return False
        if thread_slice_ns(tid) != want_ns:
            log.warning(f'sched_slice_us {slice_us:g}: this kernel ({platform.release()}) does '
                        'not take custom slices (EEVDF, Linux >= 6.12); its default stays')
            return False
        done += 1
    if done:
        log.info(f'scheduling slice {want_ns / 1e3:g} us on {done} of {len(tids)} threads')
    return done > 0


def apply_scheduling(node, priority: int, slice_us: float, realtime: bool) -> str:
    """The scheduling a node's parameters ask for: SCHED_FIFO ``priority``
    (:func:`apply_realtime_priority`) or, where that is 0 or not permitted, a fair-scheduler
    slice of ``slice_us`` (:func:`apply_sched_slice`); neither with sim time (``realtime``
    False). Returns ``'fifo'``, ``'slice'`` or ``'default'``."""
    if apply_realtime_priority(node, priority, realtime):
        return 'fifo'
    if realtime and apply_sched_slice(node, slice_us):
        return 'slice'
    return 'default'


def executor_from_env():
    """The executor class named by ``GIMBAL_EXECUTOR``: ``events`` (default) or
    ``single_threaded``.

    ``events`` is rclpy's C++ ``EventsExecutor`` (``rclpy.experimental``, in Jazzy's rclpy 7.1).
    Measured on the whole stack at 1 kHz in real time (``scripts/bench_realtime.sh``): 100 % of
    the states answered and 1.14 cores, against 98.7 % and 1.61 cores with the Python
    ``SingleThreadedExecutor``, whose wait-set rebuild per callback costs about 0.2 ms. The
    Python executor stays available as the fallback.
    """
    name = os.environ.get('GIMBAL_EXECUTOR', 'events')
    if name == 'single_threaded':
        return SingleThreadedExecutor
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor
    raise SystemExit(f'GIMBAL_EXECUTOR={name!r} is not one of {EXECUTORS}')


def freeze_heap() -> int:
    """Collect, then move every object alive now out of the cyclic collector's reach
    (``gc.freeze``); returns how many were frozen.

    A node's heap after start-up lives until the process ends: about 85 000 tracked objects
    after the imports (rclpy, numpy, scipy, numba, Pinocchio), 140 000-155 000 with the
    composed nodes built. A collection of the oldest generation scans all of it with the GIL
    held: 50-80 ms for the 85 000 (measured on this machine kind beside another job), that is
    50-80 missed cycles of a 1 kHz loop, whenever the collector gets there. Frozen objects are
    never scanned again, so such a collection looks only at what was allocated since.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def release_heap() -> int:
    """Undo :func:`freeze_heap` and collect; returns how many unreachable objects were found.

    Called once the nodes are destroyed. The nodes sit in reference cycles (their callbacks
    are their bound methods) and frozen objects are never collected, not even at interpreter
    exit, so without this the nodes and all they hold outlive the process's teardown: nanobind
    then reports every object of its modules still alive (``nanobind: leaked 3 instances!
    ... "ruckig.Trajectory"``, with dozens of types and functions, in the log of every node that
    had planned a slew).
    """
    gc.unfreeze()
    return gc.collect()


def spin_node(node_cls, args=None, executor_cls=None) -> None:
    """Create ``node_cls()`` and spin it until SIGINT, SIGTERM or SIGHUP; exit code 0 on a clean
    stop.

    Each of the three signals sets a stop flag (Python handlers; rclpy's own, which shut the
    context down at once, are not installed): the callbacks stop within :data:`SPIN_SLICE_S`
    (0.1 s), the nodes are destroyed while the context is still valid, then it is shut down.
    With rclpy's handlers a callback that was publishing when the signal came raised
    "publisher's context is invalid", and rclpy's EventsExecutor logged it as ``[FATAL]
    Exception in 'subscriptions' callback`` with a traceback (seen in 8 of 67 controller logs of
    the suite), though the node then exited cleanly. A second SIGINT while the stop is under way
    raises KeyboardInterrupt (a Ctrl-C that insists). The executor runs callbacks for 0.1 s at
    a time and the flag is re-checked in between, so a stop takes at most 0.1 s to be seen, with
    or without traffic (a Python handler runs only between callbacks). SIGUSR1 dumps every
    thread's stack to stderr. Once the nodes are built, the heap is frozen (:func:`freeze_heap`),
    so that no collection of it stalls a callback.
    """
    spin_nodes([node_cls], args, executor_cls)


def spin_nodes(node_classes, args=None, executor_cls=None) -> None:
    """:func:`spin_node` for several nodes in one process and one executor (composed mode):
    each keeps its own name, parameters and topics; they are created in the order given and
    stopped in reverse."""
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)

    tearing_down = threading.Event()

    def on_signal(signum, _frame):
        if signum == signal.SIGINT and stop.is_set() and not tearing_down.is_set():
            raise KeyboardInterrupt
        stop.set()

    # SIGHUP: a closed terminal (e.g. an SSH session that dropped, with the node started by
    # `ros2 run` in it) stops the nodes as SIGINT does, instead of killing the process. A node
    # with ``drain`` (the bag recorder) still takes what DDS has queued for it after the stop.
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    nodes, executor = [], None
    try:
        executor = (executor_cls or executor_from_env())()
        for cls in node_classes:
            try:
                nodes.append(cls())
            except Exception:  # noqa: BLE001
                if rclpy.ok():
                    raise
                # The context was shut down while the node was being built (its next
                # create_publisher raised "context is invalid"): a stop, not a failure.
                print(f'{cls.__name__}: stopped during start-up', file=sys.stderr)
                return
            executor.add_node(nodes[-1])
        # Times every collection from here on (the nodes' diagnostics) and says what was frozen.
        process_gc_pauses().frozen_objects = freeze_heap()
        # A future that never completes: each call runs every callback due for 0.1 s, then the
        # flag is looked at. One spin_once per callback (about 10 a lockstep step) cost the
        # composed stack's main thread a call into the executor and rclpy.ok() each time.
        never = Future()
        while rclpy.ok() and not stop.is_set():
            try:
                executor.spin_until_future_complete(never, timeout_sec=SPIN_SLICE_S)
            except Exception:  # noqa: BLE001
                # rclpy raises from inside the executor while a shutdown is under way (RCLError
                # "context is not valid"; a pybind11 conversion error in take_message), e.g.
                # a node's own rclpy.try_shutdown (exit_when_done). Give a shutdown in progress
                # a moment to complete; a real error still propagates.
                time.sleep(0.2)
                if rclpy.ok():
                    raise
        if stop.is_set() and rclpy.ok():
            for node in nodes:
                if hasattr(node, 'drain'):
                    node.drain(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    finally:
        tearing_down.set()
        # Release the nodes from the executor first: destroy_node() waits until no executor
        # holds the node's handle (seen hanging there in rclpy's destroy_when_not_in_use()).
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
            for node in nodes:
                try:
                    executor.remove_node(node)  # what rclpy.spin() does: drop every reference
                except Exception:  # noqa: BLE001  (already gone with the shutdown)
                    pass
        for node in reversed(nodes):
            _close(node)
        rclpy.try_shutdown()
        nodes.clear()
        executor = None
        release_heap()
        # The process is ending: a stop signal now (a script stopping a node that is exiting by
        # itself, e.g. the commander's exit_when_done) must not kill it during the interpreter's
        # finalization, which puts SIG_DFL back for every Python handler (seen: exit -2).
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)


def _close(node) -> None:
    if hasattr(node, 'close'):
        node.close()
    if getattr(node, 'published', None) is not None:
        # The context may be shut down already: plain stderr, not rosout.
        print(f'[{node.get_name()}] {format_published(node.published)}', file=sys.stderr)
    # A rare hang inside rcl/DDS participant teardown (destroy_when_not_in_use) blocks with
    # the GIL held; the C-level watchdog dumps every stack to the log for diagnosis if it
    # lasts DESTROY_DIAGNOSE_AFTER_S (run_stack.sh then kills the node).
    faulthandler.dump_traceback_later(DESTROY_DIAGNOSE_AFTER_S, exit=False)
    try:
        node.destroy_node()
    finally:
        faulthandler.cancel_dump_traceback_later()

"""Serialized subscriptions taken with their DDS reception time, by a thread of their own.

A recorder that stamps a message with the clock when its Python callback runs stamps the
callback's scheduling: the GIL, its other threads, the executor's queue. rosbag2 records the
middleware's reception time instead (``received_timestamp`` of the message info, taken by
Fast DDS as the sample arrives). rclpy 7.1.6's ``EventsExecutor`` cannot hand a callback the
message info (a two-argument callback raises ``SystemError: null argument to internal
routine``), and the Python ``SingleThreadedExecutor`` costs about 0.2 ms per callback, so
:class:`ReceptionTaker` takes the messages itself: its subscriptions live on a node of their
own that no executor spins, and one thread waits on a wait set over them and takes every
ready message with its info, in order per subscription, until DDS has none left.

Nothing is left behind: :meth:`ReceptionTaker.stop` stops the thread, then takes what DDS
still holds for each subscription before the node goes. A failure of the thread is kept in
:attr:`ReceptionTaker.error` and printed; the owner reports it (a recorder fails its bag's
accounting rather than lose messages in silence).
"""
from __future__ import annotations

import sys
import threading
import traceback

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

#: Longest wait of the thread for a message before it looks at new subscriptions and the stop
#: flag (ns).
WAIT_NS = 50_000_000


def _never_called(_msg) -> None:  # the node is not spun: its callbacks never run
    raise AssertionError('ReceptionTaker subscriptions are taken, not spun')


class ReceptionTaker:
    """Subscriptions whose messages reach ``on_message(raw, received_ns)`` from one thread.

    ``received_ns`` is the message info's ``received_timestamp`` (ns since the epoch, the
    system clock, as ``Node.get_clock()`` without sim time); where the middleware gives 0, the
    system clock when the message was taken.

    Parameters
    ----------
    name : str
        Name of the node that holds the subscriptions (``<owner>_reader``).
    context : rclpy.context.Context
        The owner's context.
    namespace : str
        The owner's namespace.
    """

    def __init__(self, name: str, context, namespace: str = ''):
        self.node = Node(name, context=context, namespace=namespace,
                         start_parameter_services=False, enable_rosout=False)
        self._clock = self.node.get_clock()
        self._subs: list = []  # [(subscription, on_message)], replaced, never mutated
        self._changed = threading.Event()
        self._running = True
        self.error: BaseException | None = None
        self.taken = 0
        self.thread = threading.Thread(target=self._loop, name='reception', daemon=True)
        self.thread.start()

    def subscribe(self, msg_cls, topic: str, qos, on_message):
        """A serialized subscription to ``topic``; its messages go to ``on_message(raw,
        received_ns)`` in the taker's thread."""
        sub = self.node.create_subscription(msg_cls, topic, _never_called, qos, raw=True)
        self._subs = [*self._subs, (sub, on_message)]
        self._changed.set()
        return sub

    def _take_all(self, sub, on_message) -> None:
        """Every message DDS holds for ``sub`` now, oldest first."""
        handle, msg_type, clock = sub.handle, sub.msg_type, self._clock
        while True:
            with handle:
                taken = handle.take_message(msg_type, True)
            if taken is None:
                return
            raw, info = taken
            received = info.get('received_timestamp', 0) if info else 0
            on_message(raw, received if received > 0 else clock.now().nanoseconds)
            self.taken += 1

    def _loop(self) -> None:
        wait_set, subs = None, []
        try:
            while self._running:
                if wait_set is None or self._changed.is_set():
                    self._changed.clear()
                    subs = self._subs
                    if not subs:
                        self._changed.wait(WAIT_NS * 1e-9)
                        continue
                    wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, self.node.context.handle)
                wait_set.clear_entities()
                for sub, _ in subs:
                    wait_set.add_subscription(sub.handle)
                wait_set.wait(WAIT_NS)
                ready = set(wait_set.get_ready_entities('subscription'))
                for sub, on_message in subs:
                    if sub.handle.pointer in ready:
                        self._take_all(sub, on_message)
        except BaseException as exc:  # noqa: BLE001 - kept for the owner, printed now
            self.error = exc
            print(f'[{self.node.get_name()}] reception thread failed: '
                  f'{"".join(traceback.format_exception(exc)).strip()}',
                  file=sys.stderr, flush=True)

    def stop(self) -> None:
        """Stop the thread, take what DDS still holds, destroy the node."""
        self._running = False
        self.thread.join(timeout=5.0)
        if self.thread.is_alive():
            raise RuntimeError('the reception thread did not stop within 5 s')
        for sub, on_message in self._subs:
            self._take_all(sub, on_message)
        self.node.destroy_node()

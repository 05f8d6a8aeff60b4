"""When the simulator node steps: lockstep (each step waits for the torque answering the last
state) or real time (wall-clock deadlines, from a thread or the executor). Mixins of
:class:`gimbal_sim.sim_node.GimbalSimNode`; the step itself is ``node._step()``.

Lockstep: state 0 goes out once the peers are subscribed (``min_subscribers`` on the joint
states, ``min_imu_subscribers`` on the IMU) plus ``start_delay_s``; then each torque that
answers the last state triggers the next step, within the bag recorder's window
(:class:`gimbal_sim.recorder_window.RecorderWindow`), or after ``lockstep_timeout_s`` without
one. Real time: deadlines every ``dt``; late and stale steps are counted
(:class:`gimbal_sim.step_accounting.StepAccounting`).
"""
from __future__ import annotations

import threading
import time

from rosgraph_msgs.msg import Clock

from gimbal_ros.accounting import PROGRESS_TOPIC
from gimbal_ros.qos import CONTROL_QOS
from gimbal_ros.runtime import steady_clock

from .step_accounting import TimerSlots, timer_next_due_s

#: Real time: the most missed slots the plant catches up on at once; after a longer stall the
#: schedule moves on (the slots are counted late either way).
CATCH_UP_STEPS = 10


class LockstepStepping:
    """Lockstep: the start-up handshake, the torque trigger, the recorder window."""

    def _start_lockstep(self) -> None:
        self.awaiting, self.await_since, self.lockstep_started = False, 0.0, False
        self.start_ready_since = None
        self.create_subscription(Clock, PROGRESS_TOPIC, self._on_recorder_progress, CONTROL_QOS)
        self.create_timer(0.01, self._lockstep_tick, clock=steady_clock())

    def _lockstep_step(self) -> None:
        self.awaiting = False
        if self.finished or not self.window.may_step(self.sim.k + 1, time.monotonic()):
            return  # a blocked window resumes from _on_recorder_progress or the tick
        self._step()

    def _on_recorder_progress(self, msg: Clock) -> None:
        k = int(round((msg.clock.sec + 1e-9 * msg.clock.nanosec) / self.sim.dt))
        if self.window.progress(k):
            self._lockstep_step()

    def _lockstep_tick(self) -> None:
        """Wall-clock supervision: the start-up handshake, the torque timeout, the recorder."""
        w = self.window
        event = w.supervise(self.count_publishers(PROGRESS_TOPIC) > 0, time.monotonic())
        log = self.get_logger()
        if event == 'appeared':
            log.info(f'bag recorder present: lockstep keeps within {w.window_steps} steps of it')
        elif event == 'gone':
            log.warning('the bag recorder is gone: stepping on without it')
            self._lockstep_step()
        elif event == 'timeout':
            log.error(f'the bag recorder took no joint state for {w.timeout_s} s (it has taken '
                      f'up to step {w.recorded_k}, the simulator is at {self.sim.k}): stepping '
                      'on without waiting for it')
            self._lockstep_step()
        elif event == 'waiting':
            self.throttle.warn('recorder', f'waiting for the bag recorder at step {self.sim.k} '
                                           f'(it has taken up to step {w.recorded_k})')
        if not self.lockstep_started:
            if self._peers_ready():
                if self.start_ready_since is None:
                    self.start_ready_since = time.monotonic()
                if time.monotonic() - self.start_ready_since >= self.values['start_delay_s']:
                    self.lockstep_started = True
                    self._publish_initial()
            return
        timeout = self.values['lockstep_timeout_s' if self.sim.k else 'lockstep_first_timeout_s']
        if self.awaiting and not self.finished and time.monotonic() - self.await_since > timeout:
            self.accounting.lockstep_timeouts += 1
            self.throttle.warn('lockstep', f'lockstep: no torque within {timeout} s at step '
                                           f'{self.sim.k}; stepping with the last torque '
                                           f'({self.accounting.lockstep_timeouts} timeouts)')
            self._lockstep_step()


class RealtimeStepping:
    """Real time: a stepping thread that sleeps to each deadline, or a 1 ms executor timer."""

    def _start_realtime(self, stepping: str) -> None:
        self.running = True
        if stepping == 'thread':
            self.thread = threading.Thread(target=self._realtime_loop, daemon=True)
            self.thread.start()
        else:  # 'executor': a 1 ms steady timer in the node's executor (composed mode)
            self.rt_timer, self.rt_ready_since = None, None
            self.rt_start_timer = self.create_timer(0.01, self._realtime_start_tick,
                                                    clock=steady_clock())

    def close(self) -> None:
        """Stop the real-time stepping thread, if any (called once the node is spun down)."""
        self.running = False
        if getattr(self, 'thread', None) is not None:
            self.thread.join(timeout=1.0)

    def _realtime_start_tick(self) -> None:
        """``realtime_stepping: executor``: start the step timer once the peers are there."""
        if self.rt_timer is not None or not self._peers_ready():
            return
        if self.rt_ready_since is None:
            self.rt_ready_since = time.monotonic()
        if time.monotonic() - self.rt_ready_since < self.values['start_delay_s']:
            return
        self._publish_initial()  # state 0
        self.rt_timer = self.create_timer(self.sim.dt, self._realtime_timer_step,
                                          clock=steady_clock())
        self.rt_slots = TimerSlots(self.sim.dt, self._timer_next_due())
        # Its work is done: left running, it was an executor event every 10 ms in the loop's
        # thread (2 of 50 stale steps followed one in a 15 s bench_callbacks run).
        self.rt_start_timer.cancel()

    def _timer_next_due(self) -> float:
        """When the step timer's next call is due (``time.perf_counter`` s: CLOCK_MONOTONIC,
        the steady clock's; :func:`gimbal_sim.step_accounting.timer_next_due_s`)."""
        return timer_next_due_s(self.rt_timer.time_until_next_call)

    def _realtime_timer_step(self) -> None:
        """One step per tick. A dispatch later than a period makes rcl skip the slots it
        passed (:class:`gimbal_sim.step_accounting.TimerSlots`): the plant takes those steps
        now, as the stepping thread does after a late wake-up, so that sim time keeps up with
        the wall (up to ``CATCH_UP_STEPS``; beyond, the schedule moves on); each is late, and
        a step that ends after the next slot is late too. A step after a skip is on the
        timer's schedule again, not late."""
        if self.finished:
            return
        slot, skipped = self.rt_slots.tick(self._timer_next_due())
        for _ in range(1 + (skipped if skipped <= CATCH_UP_STEPS else 0)):
            if self.finished:
                break
            self._step()
        self.accounting.count_lateness(time.perf_counter() - (slot + self.sim.dt), skipped)

    def _realtime_loop(self) -> None:
        while self.running and not self._peers_ready():
            time.sleep(0.01)
        time.sleep(self.values['start_delay_s'])
        self._publish_initial()  # state 0
        period = self.sim.dt
        next_deadline = time.perf_counter() + period
        while self.running and not self.finished:
            remaining = next_deadline - time.perf_counter()
            # A plain sleep to the deadline (hrtimer, ~50 us late at SCHED_OTHER, ~10 us at
            # SCHED_FIFO). Tried and dropped: finishing the wait in a sleep(0) spin, which held
            # the GIL against the executor thread that takes the torques (more stale steps,
            # more CPU; scripts/bench_realtime.sh).
            if remaining > 0:
                time.sleep(remaining)
            try:
                self._step()
            except Exception:  # noqa: BLE001
                # SIGINT shuts the context down under this thread: its next publish raises
                # RCLError ("publisher's context is invalid"). That is the end of the run, not
                # an error; anything else still propagates.
                if not self.context.ok():
                    break
                raise
            next_deadline += period
            lag = time.perf_counter() - next_deadline
            self.accounting.count_lateness(lag)
            if lag > CATCH_UP_STEPS * period:  # a long stall: re-anchor the schedule
                next_deadline = time.perf_counter() + period

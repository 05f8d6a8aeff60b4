"""QoS of the stack's streams (one definition for every node)."""
from rclpy.qos import QoSProfile, ReliabilityPolicy

#: 1 kHz streams: reliable, 1000 samples of history (1 s at 1 kHz), so that a subscriber that
#: falls behind for a moment (the recorder on a loaded core) does not lose samples: with
#: KEEP_LAST the writer overwrites what a slow reader has not acknowledged. Depth 100 lost 4.6 %
#: of the joint states to the recorder in real time on a loaded 2-core machine.
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: Subscriptions that must never drop (the recorder): a deep reliable queue.
RECORDER_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
#: Subscriptions of the control nodes: reliable but shallow, so that a node that fell behind
#: (a restart, a loaded core) acts on the newest sample instead of working through a backlog
#: of stale ones (seen: a restarted controller controlling on 1-4 s old joint states diverged).
CONTROL_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
#: The loop's own 1 kHz inputs at the controller (joint states, reference, base IMU) and at
#: the simulator (torque): reliable, depth 1, so a node that fell behind takes only the newest
#: sample. A torque for a state that a newer one has replaced is never applied, and working
#: through that backlog is what made one late cycle several (stale steps per late spell of the
#: composed real-time stack, runs of 12-20 s: 2.36-2.60 at depth 5, 1.44-2.20 at depth 1).
#: Lockstep loses nothing by it: one sample of each is in flight at a time there. The
#: stabilizer keeps CONTROL_QOS: its joint states are outside the lockstep handshake (depth 1
#: lost /los/error samples in lockstep), and its reference is smoother for every IMU sample
#: taken. Commands keep CONTROL_QOS too (a burst of them must not lose one).
LOOP_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)

"""QoS of the stack's streams (one definition for every node)."""
from rclpy.qos import QoSProfile, ReliabilityPolicy

#: 1 kHz streams: reliable, 100 samples of history (0.1 s), so that a subscriber that falls
#: behind for a moment (a recorder, a loaded core) does not lose samples.
STREAM_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
#: Subscriptions that must never drop (the recorder): a deep reliable queue.
RECORDER_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)

"""Process entry point shared by the nodes: init, spin, clean shutdown on SIGINT/SIGTERM."""
from __future__ import annotations

import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def spin_node(node_cls, args=None, executor_cls=SingleThreadedExecutor) -> None:
    """Create ``node_cls()`` and spin it until SIGINT/SIGTERM; exit code 0 on a clean stop."""
    rclpy.init(args=args)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = None
    try:
        node = node_cls()
        executor = executor_cls()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    finally:
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()

"""Process entry point shared by the nodes: init, spin, clean shutdown on SIGINT/SIGTERM."""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


def spin_node(node_cls, args=None, executor_cls=SingleThreadedExecutor) -> None:
    """Create ``node_cls()`` and spin it until SIGINT/SIGTERM; exit code 0 on a clean stop."""
    # rclpy's own handlers (SIGINT and SIGTERM) shut the context down and wake the executor.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.ALL)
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

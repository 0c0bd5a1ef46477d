"""The test side of the DDS tests: one node on its own executor in the test module's context."""
import time


class ProbeNode:
    """A test node ``name`` in ``context`` with its own single-threaded executor; subclasses
    add the subscriptions and publishers they need to ``self.node``."""

    def __init__(self, context, name):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.node = rclpy.create_node(name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout, step=0.02):
        """Spin until ``predicate()`` holds (True) or ``timeout`` seconds pass (False)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=step)
            if predicate():
                return True
        return False

    def spin_for(self, seconds):
        self.spin_until(lambda: False, seconds)

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()

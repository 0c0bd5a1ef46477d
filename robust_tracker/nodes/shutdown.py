"""How every node executable starts, spins and stops: one way for all four nodes.

A robot must stop, and a launch file must see exit code 0, whenever SIGINT (Ctrl-C, ``ros2
launch`` shutting down) or SIGTERM arrives: during the module's imports, while the node is being
built, while it spins, while a large message is being taken, and inside ``destroy_node``.

* During the imports (:class:`QuietImports`): a signal ends the process at once with exit code 0
  and no traceback (nothing has been published yet, so there is nothing to stop). Before the
  node module's first line (the interpreter's start-up, ``robust_tracker/__init__``) Python's
  default applies.
* From then on (:func:`run`) a signal only records a stop request; it never raises inside rclpy
  (an exception raised in the middle of the executor, e.g. while a subscription's handle is in
  use, left the node deadlocked in ``destroy_node``: issue 12 item 2). The spin loop polls the
  request every :data:`POLL_PERIOD` and returns; then, with further signals ignored, the node's
  ``stop`` hook publishes its final command (tracker_node: zero velocity, acknowledged), the node is
  destroyed and the context shut down. Every step of that clean-up is bounded, so a signal ends
  the process within about a second whatever it was doing.

rclpy's own signal handlers are not installed (``SignalHandlerOptions.NO``): they shut the context
down before the final zero command could be published.
"""
import os
import signal
import sys
import threading

POLL_PERIOD = 0.05     # s, longest wait of the spin loop before it looks at a stop request
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _exit_quietly(signum, frame):
    # os._exit, not an exception: raised inside an extension's import (numpy's C code) an
    # exception comes back as an ImportError with a traceback. Nothing exists yet to clean up.
    os._exit(0)


class QuietImports:
    """SIGINT/SIGTERM while a node module's imports run end the process at once with exit code 0
    and no traceback, when the module runs as the program (``python -m``, or the console script
    named ``executable`` as ``ros2 run`` starts it). Create it before the heavy imports, call
    :meth:`done` after them. Imported as a library (a test, the demo), it changes nothing."""

    def __init__(self, module_name, executable):
        self._previous = {}
        program = (module_name == '__main__'
                   or os.path.basename(sys.argv[0] if sys.argv else '') == executable)
        if program and threading.current_thread() is threading.main_thread():
            for signum in _SIGNALS:
                self._previous[signum] = signal.signal(signum, _exit_quietly)

    def done(self):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}


class StopRequest:
    """The signal handler of a running node: records the first SIGINT/SIGTERM, raises nothing."""

    def __init__(self):
        self.signal = None

    def __call__(self, signum, frame):
        if self.signal is None:
            self.signal = signum

    @property
    def requested(self):
        return self.signal is not None

    def install(self):
        for signum in _SIGNALS:
            signal.signal(signum, self)
        return self


def ignore_signals():
    """From here on signals change nothing: the bounded clean-up runs to its end."""
    for signum in _SIGNALS:
        signal.signal(signum, signal.SIG_IGN)


def spin_until_stopped(node, request, on_error=None):
    """Spin ``node`` until ``request`` holds a signal or the context is shut down.

    A ``RuntimeError`` from the middleware handing over a message (seen once under load, from
    ``take_message``) is logged and the message dropped instead of ending the node;
    ``on_error(node)`` (if given) is called then, e.g. to publish zero velocity meanwhile.
    """
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not request.requested and node.context.ok():
            try:
                executor.spin_once(timeout_sec=POLL_PERIOD)
            except RuntimeError as error:
                if not node.context.ok():
                    break
                node.get_logger().error('dropped a message the middleware could not hand over '
                                        '(%s)' % error, throttle_duration_sec=5.0)
                if on_error is not None:
                    on_error(node)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.0)


def wants_help(args=None):
    """True when the command line (``args``, default ``sys.argv``) asks for ``-h``/``--help``
    before any ``--ros-args``."""
    argv = list(sys.argv[1:] if args is None else args)
    if '--ros-args' in argv:
        argv = argv[:argv.index('--ros-args')]
    return '-h' in argv or '--help' in argv


def print_help(module_name, name):
    """The node's usage and its module docstring (topics, parameters, behaviour)."""
    doc = sys.modules[module_name].__doc__ or ''
    print('usage: ros2 run robust_tracker %s [--ros-args -p NAME:=VALUE -r OLD:=NEW ...]\n'
          '       python -m %s [--ros-args ...]\n\n%s\n'
          'Every topic, parameter (type, default, range), QoS and failure: docs/nodes.md.'
          % (name, 'robust_tracker.nodes.' + name, doc.strip()))


def run(make_node, name, args=None, stop=None, on_error=None, startup_errors=()):
    """Run a node executable the canonical way and return its exit code.

    ``make_node()`` builds the node; ``stop(node)`` (optional) publishes its final command before
    the node is destroyed; ``on_error`` see :func:`spin_until_stopped`. An exception of
    ``startup_errors`` while building the node is one ``cannot start`` line and exit code 1; a
    signal at any point is exit code 0. ``-h``/``--help`` prints the node's usage and exits 0
    without joining ROS.
    """
    if wants_help(args):
        print_help(make_node.__module__, name)
        return 0
    import rclpy
    import rclpy.logging
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    request = StopRequest().install()
    node = None
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = make_node()
        spin_until_stopped(node, request, on_error)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except startup_errors as error:
        if node is not None:
            raise
        rclpy.logging.get_logger(name).error('cannot start: %s' % error)
        code = 1
    finally:
        ignore_signals()
        if node is not None:
            if stop is not None and node.context.ok():
                stop(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code

"""Starting and stopping the package's executables as separate processes on loopback.

Used by the demo (and anything else that starts nodes for a person): every process it starts runs
with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and one ``ROS_DOMAIN_ID`` of the caller's own, so
no DDS discovery leaves the machine. The nodes' own defaults for real robots are untouched.
"""
import os
import signal
import subprocess
import sys
import time

# The executables (``ros2 run robust_tracker NAME``, setup.py's console_scripts) and the module
# each runs; test_architecture checks this against setup.py.
EXECUTABLE_MODULES = {
    'design_controller': 'robust_tracker.design',
    'tracker_node': 'robust_tracker.nodes.tracker_node',
    'pioneer_sim_node': 'robust_tracker.nodes.pioneer_sim_node',
    'leader_follower_node': 'robust_tracker.nodes.leader_follower_node',
    'reference_publisher': 'robust_tracker.nodes.reference_publisher',
    'bag_record': 'robust_tracker.bags.record',
    'bag_play': 'robust_tracker.bags.play',
    'bag_report': 'robust_tracker.bags.report',
    'identify_base': 'robust_tracker.bags.identify_base',
    'formation_node': 'robust_tracker.nodes.formation_node',
}


def loopback_environment(domain_id=None):
    """A copy of the environment with loopback-only discovery and a private domain id."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    if domain_id is None:
        domain_id = 10 + os.getpid() % 90
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class NodeProcess:
    """One of the package's executables (a key of :data:`EXECUTABLE_MODULES`) as a
    ``python -m`` child with its output in a log file; ``namespace`` (e.g. ``robot_1``) puts the
    node and its relative topics under ``/robot_1`` (``--ros-args -r __ns:=/robot_1``)."""

    def __init__(self, executable, arguments=(), parameters=None, remaps=None, env=None,
                 log_dir='.', name=None, namespace=None):
        self.name = name or (executable if not namespace else
                             '%s_%s' % (namespace.strip('/').replace('/', '_'), executable))
        command = [sys.executable, '-m', EXECUTABLE_MODULES[executable]] + list(arguments)
        ros_args = []
        if namespace:   # the node and all its relative topics under /namespace
            ros_args += ['-r', '__ns:=/%s' % namespace.strip('/')]
        for key, value in (parameters or {}).items():
            if isinstance(value, bool):
                value = 'true' if value else 'false'
            ros_args += ['-p', '%s:=%s' % (key, value)]
        for old, new in (remaps or {}).items():
            ros_args += ['-r', '%s:=%s' % (old, new)]
        if ros_args:
            command += ['--ros-args'] + ros_args
        os.makedirs(log_dir, exist_ok=True)
        self.log_path = os.path.join(log_dir, self.name + '.log')
        self._log = open(self.log_path, 'w')
        self.process = subprocess.Popen(command, stdout=self._log, stderr=subprocess.STDOUT,
                                        env=env or loopback_environment())

    def running(self):
        return self.process.poll() is None

    def stop(self, timeout=10.0):
        """SIGINT (the nodes' clean shutdown: zero velocity, bags closed), then SIGKILL."""
        stop_process(self.process, signal.SIGINT, timeout)
        self._log.close()
        return self.process.returncode

    def log_tail(self, lines=5):
        with open(self.log_path) as handle:
            return ''.join(handle.readlines()[-lines:])


def stop_process(process, sig=signal.SIGTERM, timeout=5.0):
    """Send ``sig`` to a running ``subprocess.Popen``, wait ``timeout`` s, then SIGKILL it."""
    if process.poll() is None:
        process.send_signal(sig)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(5.0)
    return process.returncode


def group_running(pgid):
    """Whether a process of group ``pgid`` still runs (zombies, which an init that does not reap
    leaves behind, do not count; without /proc, whether the group exists at all)."""
    if not os.path.isdir('/proc'):
        try:
            os.killpg(pgid, 0)
            return True
        except (ProcessLookupError, PermissionError):
            return False
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open('/proc/%s/stat' % entry) as handle:
                fields = handle.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != 'Z':
            return True
    return False


def stop_process_group(process, sig=signal.SIGINT, timeout=5.0):
    """Like :func:`stop_process` for a process started with ``start_new_session=True`` (a
    ``ros2 run`` or ``ros2 launch`` wrapper): ``sig`` and, after ``timeout`` s, SIGKILL go to its
    whole process group, so no node it started outlives it (even when the wrapper has exited)."""
    def signal_group(which):
        try:
            os.killpg(process.pid, which)
        except (ProcessLookupError, PermissionError):
            pass
    signal_group(sig)
    deadline = time.monotonic() + timeout
    # the wrapper may be gone while a child still runs: a group without its leader
    while ((process.poll() is None or group_running(process.pid))
           and time.monotonic() < deadline):
        time.sleep(0.1)
    if process.poll() is None or group_running(process.pid):
        signal_group(signal.SIGKILL)
        process.wait(5.0)
        # SIGKILL is delivered asynchronously: wait until the group's last process has died
        deadline = time.monotonic() + 5.0
        while group_running(process.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
    return process.returncode


def stop_all(processes, timeout=10.0):
    """Stop processes in reverse start order; returns {name: exit code}."""
    return {p.name: p.stop(timeout) for p in reversed(processes)}


def wait_until(predicate, timeout, period=0.1):
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass; returns its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(period)

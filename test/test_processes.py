"""robust_tracker.processes: stopping a wrapper's whole process group."""
import signal
import subprocess
import sys
import time

from robust_tracker.processes import group_running, stop_process_group

# a wrapper (exits on SIGINT) whose child ignores SIGINT, as a node that outlives `ros2 run`
WRAPPER = ('import subprocess, sys, time\n'
           'subprocess.Popen([sys.executable, "-c", "import signal, time; '
           'signal.signal(signal.SIGINT, signal.SIG_IGN); print(1, flush=True); time.sleep(60)"])\n'
           'time.sleep(60)\n')


def test_stop_process_group_leaves_no_child_behind():
    proc = subprocess.Popen([sys.executable, '-c', WRAPPER], start_new_session=True)
    time.sleep(1.0)                      # the child is up
    assert group_running(proc.pid)
    started = time.monotonic()
    stop_process_group(proc, signal.SIGINT, timeout=1.0)
    assert proc.poll() is not None
    assert not group_running(proc.pid), 'a child of the wrapper survived'
    assert time.monotonic() - started < 10.0


def test_stop_process_group_of_a_process_already_gone():
    proc = subprocess.Popen([sys.executable, '-c', 'pass'], start_new_session=True)
    proc.wait(10.0)
    assert stop_process_group(proc, signal.SIGINT, timeout=1.0) == 0

"""tracker_node as a managed (lifecycle) node, driven through its lifecycle services
(lifecycle_msgs/srv/ChangeState and GetState on /tracker_node/change_state, /tracker_node/get_state)
with ``autostart:=false``, over real DDS (``start_tracker``: loopback, this run's domain).

What must hold: nothing on cmd_vel unless active (odometry and a path are offered all along),
deactivate publishes one zero and then nothing, an unusable controller_file makes configure fail
cleanly (the node stays unconfigured and a good value configures it), parameters are validated in
every state, and cleanup/shutdown take the node down without a traceback.
"""
import signal
import time

import pytest

from robust_tracker.config import config_path

from test_tracker_node import (call_set_parameters, output, start_tracker,  # noqa: F401
                               value_of, why)

SERVICE_TIMEOUT = 10.0     # s, a transition's service call (deactivate waits for the zero's ack)


class Lifecycle:
    """Clients of /tracker_node/change_state and /tracker_node/get_state on the harness node."""

    def __init__(self, harness, node_name='/tracker_node'):
        from lifecycle_msgs.srv import ChangeState, GetState
        self.h = harness
        self._change = harness.node.create_client(ChangeState, node_name + '/change_state')
        self._get = harness.node.create_client(GetState, node_name + '/get_state')
        self._types = ChangeState, GetState
        assert self._change.wait_for_service(timeout_sec=SERVICE_TIMEOUT)
        assert self._get.wait_for_service(timeout_sec=SERVICE_TIMEOUT)

    def _call(self, client, request):
        future = client.call_async(request)
        assert self.h.spin_until(future.done, SERVICE_TIMEOUT), 'no answer from the lifecycle service'
        return future.result()

    def state(self):
        return self._call(self._get, self._types[1].Request()).current_state.label

    def change(self, transition):
        """Trigger ``transition`` (a lifecycle_msgs/Transition id); True if it succeeded."""
        from lifecycle_msgs.msg import Transition
        request = self._types[0].Request(transition=Transition(id=transition))
        return self._call(self._change, request).success


def transitions():
    from lifecycle_msgs.msg import Transition
    return Transition


def cmd_publishers(h):
    return h.node.count_publishers('/cmd_vel')


def test_commands_only_while_active_and_deactivate_publishes_one_zero(start_tracker):
    T = transitions()
    proc, h = start_tracker('-p', 'autostart:=false', ready='diagnostics')
    life = Lifecycle(h)
    h.publish_line()                                   # odometry flows, a path is latched
    assert life.state() == 'unconfigured'
    h.spin_for(1.0)
    assert not h.cmds and cmd_publishers(h) == 0, 'unconfigured node publishes cmd_vel'
    assert value_of(h.diagnostics[-1], 'lifecycle') == 'unconfigured'

    assert life.change(T.TRANSITION_CONFIGURE) and life.state() == 'inactive'
    assert h.spin_until(lambda: cmd_publishers(h) == 1, 5.0)      # the publisher exists ...
    h.spin_for(1.5)
    assert not h.cmds, 'inactive node published on cmd_vel'      # ... and stays silent
    assert value_of(h.diagnostics[-1], 'state') == 'inactive'

    assert life.change(T.TRANSITION_ACTIVATE) and life.state() == 'active'
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'active node does not track the latched path')
    h.spin_for(0.5)
    assert abs(h.cmds[-1][1]) > 0.01

    mark = time.monotonic()
    assert life.change(T.TRANSITION_DEACTIVATE) and life.state() == 'inactive'
    h.spin_for(1.5)
    # from the call on: tracking commands until the transition ran, then its one zero, last
    after = [c for c in h.cmds if c[0] > mark]
    assert after and after[-1][1:3] == (0.0, 0.0) and all(abs(c[1]) > 0.01 for c in after[:-1]), \
        why(h, proc, 'deactivate must publish exactly one zero, then nothing: %r'
            % [c[1:3] for c in after])

    # activate again: tracking resumes (from rest, the same path)
    mark = time.monotonic()
    assert life.change(T.TRANSITION_ACTIVATE)
    assert h.spin_until(lambda: h.moving(mark), 5.0), why(h, proc, 'no resume after activate')

    # deactivate + cleanup: unconfigured, the publisher gone; then shutdown: finalized
    assert life.change(T.TRANSITION_DEACTIVATE) and life.change(T.TRANSITION_CLEANUP)
    assert life.state() == 'unconfigured'
    assert h.spin_until(lambda: cmd_publishers(h) == 0, 5.0)
    mark = time.monotonic()
    assert life.change(T.TRANSITION_UNCONFIGURED_SHUTDOWN) and life.state() == 'finalized'
    h.spin_for(0.5)
    assert not [c for c in h.cmds if c[0] > mark]
    assert proc.poll() is None and h.all_finite()
    text = output(proc)
    assert text.count('configured: controller') == 1 and 'cleaned up' in text
    assert 'Traceback' not in text


def test_bad_controller_file_fails_configure_cleanly(start_tracker, tmp_path):
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.parameter import Parameter
    T = transitions()
    proc, h = start_tracker('-p', 'autostart:=false', '-p', 'controller_file:=/nonexistent/k.yaml',
                            ready='diagnostics')
    life = Lifecycle(h)
    h.publish_line()
    assert not life.change(T.TRANSITION_CONFIGURE)
    assert life.state() == 'unconfigured'
    assert h.spin_until(lambda: value_of(h.diagnostics[-1], 'state') == 'configure_failed', 3.0)
    status = h.diagnostics[-1]
    assert status.level == DiagnosticStatus.ERROR and 'not found' in value_of(status, 'stop reason')
    # parameters are validated while unconfigured, as in every state: bad ones refused
    [bad] = call_set_parameters(h, [Parameter('odom_timeout', Parameter.Type.DOUBLE, -1.0)])
    assert not bad.successful and 'range' in bad.reason
    unstable = tmp_path / 'unstable.yaml'
    unstable.write_text(open(config_path('controller.yaml')).read().replace(
        'A: [-3.19165447e-08', 'A: [3.0'))
    [bad] = call_set_parameters(h, [Parameter('controller_file', Parameter.Type.STRING,
                                              str(unstable))])
    assert not bad.successful and 'unstable' in bad.reason
    h.spin_for(1.0)
    assert not h.cmds and cmd_publishers(h) == 0
    # a good file: taken, but autostart is off, so the node waits for configure
    # (not the paper's controller.yaml: its loop with the Pioneer's 0.46 s lag is unstable
    # above 0.6 m/s, and the node refuses it)
    [good] = call_set_parameters(h, [Parameter('controller_file', Parameter.Type.STRING,
                                               config_path('controller_lagaware.yaml'))])
    assert good.successful, good.reason
    h.spin_for(0.5)
    assert life.state() == 'unconfigured' and not h.cmds
    assert life.change(T.TRANSITION_CONFIGURE) and life.change(T.TRANSITION_ACTIVATE)
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not tracking after configure + activate')
    text = output(proc)
    assert text.count('configure failed') == 1 and '/nonexistent/k.yaml' in text, text
    assert 'Traceback' not in text


@pytest.mark.parametrize('state', ['inactive', 'active'])
def test_sigint_in_each_state_exits_0_and_commands_nothing_new_when_inactive(start_tracker, state):
    T = transitions()
    proc, h = start_tracker('-p', 'autostart:=false', ready='diagnostics')
    life = Lifecycle(h)
    h.publish_line()
    assert life.change(T.TRANSITION_CONFIGURE) and life.change(T.TRANSITION_ACTIVATE)
    assert h.spin_until(h.moving, 5.0), why(h, proc, 'not moving')
    if state == 'inactive':
        assert life.change(T.TRANSITION_DEACTIVATE)
    h.spin_for(0.3)
    mark = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert h.spin_until(lambda: proc.poll() is not None, 10.0), why(h, proc, 'no exit on SIGINT')
    h.spin_for(0.3)
    after = [c for c in h.cmds if c[0] > mark]
    if state == 'inactive':
        assert not after, 'an inactive node published on SIGINT'
    else:
        assert after and after[-1][1:3] == (0.0, 0.0), 'the last command is not zero'
    assert h.cmds[-1][1:3] == (0.0, 0.0)
    text = proc.stdout.read()
    assert proc.returncode == 0 and 'Traceback' not in text, text

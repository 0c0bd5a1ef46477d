#!/usr/bin/env python3
"""The generated tables of docs/nodes.md, read from the executables themselves so they cannot drift.

    python docs/generate_nodes.py           rewrite the generated blocks of docs/nodes.md
    python docs/generate_nodes.py --check   exit 1, with a diff, when docs/nodes.md is stale

Every node of ``processes.EXECUTABLE_MODULES`` (a module under ``robust_tracker/nodes/``) is built
in this process as ``ros2 run`` builds it, with its default parameters, under a namespace of its
own, and read back: each parameter's ``ParameterDescriptor`` (type, range, constraints,
read-only, description) and default value, each publisher and subscription with its message type
and QoS. A node is built once more for each entry of :data:`VARIANTS`, for the topics that exist
only with a parameter set. Every other executable is a command-line tool: its argparse parser is
read from its ``main``.

Only the blocks between ``<!-- BEGIN generated: NAME -->`` and ``<!-- END generated: NAME -->``
are rewritten. The last column of a topic table ("carries") is written by hand and kept, topic by
topic, when the block is regenerated; a topic without one makes ``--check`` fail.

The nodes join DDS while they are built: discovery is kept on the loopback interface
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and, unless ``ROS_DOMAIN_ID`` is set, on a domain of
this run's own.
"""
import argparse
import difflib
import importlib
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from robust_tracker.config import config_path  # noqa: E402
from robust_tracker.processes import EXECUTABLE_MODULES, loopback_environment  # noqa: E402

DOC = os.path.join(ROOT, 'docs', 'nodes.md')
COMMAND = 'python docs/generate_nodes.py'
NAMESPACE = 'generate_nodes'   # every relative topic shows up under /generate_nodes/
CONFIG_DIR = os.path.dirname(config_path('tracker.yaml'))
BEGIN = '<!-- BEGIN generated: %s -->'
END = '<!-- END generated: %s -->'
# Parameter sets under which a node creates topics it does not create by default.
VARIANTS = {
    'tracker_node': [['use_stamped_cmd_vel:=true'], ['localization_topic:=localization'],
                     ['localization_topic:=localization', 'localization_type:=odometry'],
                     ['safety_scan_topic:=scan']],
    'pioneer_sim_node': [['leader_mode:=cmd_vel'], ['robots:=[robot_0, robot_1]'],
                         ['localization_offset:=[1.0, 0.0, 0.3]']],
    'leader_follower_node': [['cooperative:=true']],
}
# Nodes that create some publishers at their first publication (pioneer_sim_node's
# localization): their variants spin this long [s] before they are read.
SPIN = {'pioneer_sim_node': 1.0}
TYPE_NAMES = {1: 'bool', 2: 'int', 3: 'double', 4: 'string', 5: 'byte[]', 6: 'bool[]',
              7: 'int[]', 8: 'double[]', 9: 'string[]'}
HIDDEN_TOPICS = ('/parameter_events', '/rosout')


def _cell(text):
    """``text`` as one markdown table cell."""
    return ' '.join(str(text).split()).replace('|', '\\|')


def _cells(line):
    """The cells of one markdown table row (``\\|`` inside a cell is not a separator)."""
    return [c.strip() for c in re.split(r'(?<!\\)\|', line.strip())[1:-1]]


def _value(value):
    """A parameter or option default as the docs show it (packaged config files by their
    repository path, so the table does not depend on where the package lives)."""
    if isinstance(value, bool):
        return '`true`' if value else '`false`'
    if isinstance(value, str):
        if value.startswith(CONFIG_DIR + os.sep):
            value = 'config/' + os.path.relpath(value, CONFIG_DIR)
        return "`'%s'`" % value
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return '`[%s]`' % ', '.join(_value(v).strip('`') for v in value)
    return '`%r`' % (value,)


# ---------------------------------------------------------------------------------------------
# nodes
# ---------------------------------------------------------------------------------------------
def _node_class(module):
    from rclpy.node import Node
    classes = [value for value in vars(module).values()
               if isinstance(value, type) and issubclass(value, Node)
               and value.__module__ == module.__name__]
    if len(classes) != 1:
        raise SystemExit('%s: expected one rclpy Node class, found %s' % (
            module.__name__, [c.__name__ for c in classes]))
    return classes[0]


def _build(cls, overrides):
    """``cls`` built with ``-p`` ``overrides`` under the namespace, on a fresh default context
    (the node classes build on the default context)."""
    import rclpy
    arguments = ['generate_nodes', '--ros-args', '--log-level', 'warn',
                 '-r', '__ns:=/' + NAMESPACE]
    for override in overrides:
        arguments += ['-p', override]
    rclpy.init(args=arguments)
    try:
        return cls()
    except BaseException:
        rclpy.try_shutdown()
        raise


def _spin(node, seconds):
    import time
    import rclpy
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def _release(node):
    import rclpy
    node.destroy_node()
    rclpy.try_shutdown()


def _topic_name(name):
    prefix = '/%s/' % NAMESPACE
    relative = name[len(prefix):] if name.startswith(prefix) else name
    return re.sub(r'\brobot_\d+/', 'robot_k/', relative)


def _type_name(msg_type):
    return '%s/%s' % (msg_type.__module__.split('.')[0], msg_type.__name__)


def _qos(profile):
    from rclpy.qos import qos_profile_sensor_data
    reliability = profile.reliability.name.lower().replace('_', ' ')
    durability = profile.durability.name.lower().replace('_', ' ')
    history = ('keep last %d' % profile.depth if profile.history.name == 'KEEP_LAST'
               else profile.history.name.lower().replace('_', ' '))
    text = '%s, %s, %s' % (reliability, durability, history)
    sensor = qos_profile_sensor_data
    if (profile.reliability, profile.durability, profile.history, profile.depth) == (
            sensor.reliability, sensor.durability, sensor.history, sensor.depth):
        text += ' (sensor data)'
    return text


def _topics(node):
    """{(topic, direction): (type, qos)} of what ``node`` created."""
    found = {}
    for direction, endpoints in (('pub', node.publishers), ('sub', node.subscriptions)):
        for endpoint in endpoints:
            if endpoint.topic_name in HIDDEN_TOPICS:
                continue
            found[(_topic_name(endpoint.topic_name), direction)] = (
                _type_name(endpoint.msg_type), _qos(endpoint.qos_profile))
    return found


def _parameters(node, hidden):
    rows = []
    for name in node.list_parameters([], 0).names:
        if name in hidden:
            continue
        descriptor = node.describe_parameter(name)
        value = node.get_parameter(name).value
        kind = 'dynamic' if descriptor.dynamic_typing else TYPE_NAMES.get(descriptor.type, '?')
        limits = []
        for span in descriptor.floating_point_range:
            limits.append('%g … %g' % (span.from_value, span.to_value)
                          + (' step %g' % span.step if span.step else ''))
        for span in descriptor.integer_range:
            limits.append('%d … %d' % (span.from_value, span.to_value)
                          + (' step %d' % span.step if span.step > 1 else ''))
        if descriptor.additional_constraints:
            limits.append(descriptor.additional_constraints)
        if descriptor.read_only:
            limits.append('read-only')
        rows.append('| `%s` | %s | %s | %s | %s |' % (
            name, kind, _value(value), _cell('; '.join(limits)) or '–',
            _cell(descriptor.description)))
    return rows


def node_block(executable, module_name, carries):
    """The generated block of one node (without its markers); ``carries`` maps (topic,
    direction, condition) to the hand-written cell."""
    module = importlib.import_module(module_name)
    cls = _node_class(module)
    from rclpy.node import Node
    probe = _build(lambda: Node('generate_nodes_probe'), [])
    hidden = set(probe.list_parameters([], 0).names)   # rclpy's own: use_sim_time, ...
    _release(probe)

    node = _build(cls, [])
    topics = {key: value + ('default',) for key, value in _topics(node).items()}
    parameters = _parameters(node, hidden)
    _release(node)
    extra = []
    for overrides in VARIANTS.get(executable, []):
        node = _build(cls, overrides)
        _spin(node, SPIN.get(executable, 0.0))
        condition = ', '.join('`%s`' % o for o in overrides)
        for key, value in _topics(node).items():
            if key not in topics or topics[key][:2] != value:
                extra.append((key, value + (condition,)))
        _release(node)

    lines = ['| topic | | type | QoS | created | carries |', '|---|---|---|---|---|---|']
    for (topic, direction), (kind, qos, condition) in list(topics.items()) + extra:
        text = carries.get((topic, direction, condition), '')
        lines.append('| `%s` | %s | %s | %s | %s | %s |' % (
            topic, direction, kind, qos, 'always' if condition == 'default' else condition, text))
    lines += ['', '| parameter | type | default | range, constraints | description |', '|---|---|---|---|---|']
    lines += parameters
    lines += ['', 'Also rclpy\'s own: %s.' % ', '.join('`%s`' % name for name in sorted(hidden))]
    return lines


# ---------------------------------------------------------------------------------------------
# command-line tools
# ---------------------------------------------------------------------------------------------
class _Parsed(Exception):
    def __init__(self, parser):
        super().__init__()
        self.parser = parser


def _parser_of(main):
    """The argparse parser ``main`` builds: its ``parse_args`` is intercepted."""
    original = argparse.ArgumentParser.parse_args

    def intercept(self, *args, **kwargs):
        raise _Parsed(self)
    argparse.ArgumentParser.parse_args = intercept
    try:
        main([])
    except _Parsed as parsed:
        return parsed.parser
    finally:
        argparse.ArgumentParser.parse_args = original
    raise SystemExit('%s never parsed its arguments' % main.__module__)


def cli_block(executable, module_name):
    module = importlib.import_module(module_name)
    main = getattr(module, 'main', None) or importlib.import_module(module_name + '.cli').main
    parser = _parser_of(main)
    formatter = parser._get_formatter()   # noqa: SLF001 (argparse's own %(default)s expansion)
    lines = ['| option | default | description |', '|---|---|---|']
    for action in parser._actions:        # noqa: SLF001
        if isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:  # noqa: SLF001
            continue
        if action.option_strings:
            name = ', '.join(action.option_strings)
            if action.nargs != 0:
                name += ' ' + formatter._format_args(action, action.dest.upper())  # noqa: SLF001
        else:
            name = formatter._format_args(action, action.dest)  # noqa: SLF001
        default = action.default
        shown = '–' if default in (None, argparse.SUPPRESS) or (
            action.nargs == 0 and default is False) else _value(default)
        text = formatter._expand_help(action) if action.help else ''  # noqa: SLF001
        lines.append('| `%s` | %s | %s |' % (name, shown, _cell(text)))
    return lines


# ---------------------------------------------------------------------------------------------
# the document
# ---------------------------------------------------------------------------------------------
def _carries(block):
    """{(topic, direction, condition): carries} of an existing block's topic table."""
    found = {}
    for line in block:
        cells = _cells(line) if line.startswith('| `') else []
        if len(cells) == 6:
            condition = 'default' if cells[4] == 'always' else cells[4]
            found[(cells[0].strip('`'), cells[1], condition)] = cells[5]
    return found


def regenerate(text):
    """``text`` with every generated block rebuilt; (new text, problems)."""
    lines = text.split('\n')
    problems = []
    for executable, module_name in EXECUTABLE_MODULES.items():
        begin, end = BEGIN % executable, END % executable
        if begin not in lines or end not in lines:
            problems.append('no block for %s: add the lines %r and %r' % (executable, begin, end))
            continue
        first, last = lines.index(begin), lines.index(end)
        if module_name.startswith('robust_tracker.nodes.'):
            block = node_block(executable, module_name, _carries(lines[first + 1:last]))
            for line in block:
                cells = _cells(line) if line.startswith('| `') else []
                if len(cells) == 6 and not cells[5]:
                    problems.append('%s: topic %s (%s) has no "carries" cell' % (
                        executable, cells[0], cells[1]))
        else:
            block = cli_block(executable, module_name)
        lines[first + 1:last] = block
    return '\n'.join(lines), problems


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--check', action='store_true',
                        help='change nothing; exit 1 with a diff when docs/nodes.md is stale')
    parser.add_argument('--doc', default=DOC, metavar='MD',
                        help='the file to check or rewrite (default: docs/nodes.md)')
    options = parser.parse_args(argv)
    environment = loopback_environment(os.environ.get('ROS_DOMAIN_ID') or None)
    for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID'):
        os.environ[key] = environment[key]
    os.environ.pop('ROS_STATIC_PEERS', None)
    shown = os.path.relpath(options.doc, ROOT)
    with open(options.doc) as handle:
        current = handle.read()
    wanted, problems = regenerate(current)
    for problem in problems:
        print('%s: %s' % (shown, problem))
    if options.check:
        if wanted != current:
            sys.stdout.writelines(difflib.unified_diff(
                current.splitlines(True), wanted.splitlines(True), shown, shown + ' as generated'))
            print('%s is stale: regenerate it with `%s`' % (shown, COMMAND))
            return 1
    elif wanted != current:
        with open(options.doc, 'w') as handle:
            handle.write(wanted)
        print('wrote %s' % shown)
    return 1 if problems else 0


if __name__ == '__main__':
    sys.exit(main())

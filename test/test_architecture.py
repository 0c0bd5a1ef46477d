"""The package's layout rules (docs/ARCHITECTURE.md), checked on the source itself.

Every import of a ``robust_tracker`` module, at module level or inside a function, is read from
the syntax tree, so a lazy import cannot hide a circle or a forbidden dependency.
"""
import ast
import os
import re

import pytest

from robust_tracker.processes import EXECUTABLE_MODULES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(ROOT, 'robust_tracker')

# Which rooms each room may import (besides itself). Lower rooms never import higher ones.
ALLOWED = {
    'config': set(),
    'design': {'config'},
    'reference': {'config'},
    'sim': {'config', 'reference'},
    'control': {'config', 'reference', 'sim'},
    'perception': {'config', 'reference'},
    'evaluate': {'config', 'reference', 'sim', 'control', 'perception'},
    # tracker_node checks a controller file's sampled loop with design.loop (numpy only)
    'nodes': {'config', 'design', 'reference', 'sim', 'control', 'perception'},
    'bags': {'config', 'reference', 'sim', 'control', 'perception', 'evaluate', 'nodes'},
    'processes': set(),
    'demo': {'config', 'design', 'reference', 'sim', 'control', 'perception', 'evaluate', 'nodes',
             'bags', 'processes'},
}
# Only these rooms may import rclpy or ROS message packages (the demo starts and watches nodes).
ROS_ROOMS = {'nodes', 'bags', 'demo'}
ROS_TOP_LEVEL = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'geometry_msgs', 'nav_msgs',
                 'sensor_msgs', 'std_msgs', 'rosgraph_msgs', 'launch', 'launch_ros'}


def _modules():
    """{dotted module name: path} of every module of the package."""
    found = {}
    for directory, _, files in os.walk(PACKAGE):
        for name in files:
            if name.endswith('.py'):
                path = os.path.join(directory, name)
                relative = os.path.relpath(path, ROOT)[:-3].replace(os.sep, '.')
                if relative.endswith('.__init__'):
                    relative = relative[:-len('.__init__')]
                found[relative] = path
    return found


MODULES = _modules()


def _imports(module, path):
    """(robust_tracker modules, other top-level packages) that ``module`` imports anywhere."""
    tree = ast.parse(open(path).read(), path)
    is_package = path.endswith('__init__.py')
    package = module if is_package else module.rpartition('.')[0]
    internal, external = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                (internal if alias.name.startswith('robust_tracker') else external).add(
                    alias.name if alias.name.startswith('robust_tracker')
                    else alias.name.split('.')[0])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            if not target.startswith('robust_tracker'):
                external.add(target.split('.')[0])
                continue
            for alias in node.names:
                candidate = target + '.' + alias.name
                internal.add(candidate if candidate in MODULES else target)
    return {name for name in internal if name in MODULES}, external


GRAPH = {}
EXTERNAL = {}
for _module, _path in MODULES.items():
    GRAPH[_module], EXTERNAL[_module] = _imports(_module, _path)


def _room(module):
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else None


def test_the_import_graph_is_read():
    """The walker sees both kinds of import (a guard against a walker that finds nothing)."""
    assert 'robust_tracker.control.interface' in GRAPH['robust_tracker.control.hinf']
    assert 'robust_tracker.evaluate.closed_loop' in GRAPH['robust_tracker.evaluate.tuning']
    assert 'rclpy' in EXTERNAL['robust_tracker.nodes.tracker_node']
    assert len(MODULES) > 30


def test_no_import_circles():
    """Depth-first search over every robust_tracker import; a back edge is a circle."""
    state = {}
    circles = []

    def visit(module, stack):
        state[module] = 'open'
        for target in sorted(GRAPH[module]):
            if target == module:
                continue
            if state.get(target) == 'open':
                circles.append(stack[stack.index(target):] + [target])
            elif target not in state:
                visit(target, stack + [target])
        state[module] = 'done'

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [module])
    assert not circles, 'import circles: %s' % ['  ->  '.join(c) for c in circles]


@pytest.mark.parametrize('module', sorted(m for m in MODULES if _room(m)))
def test_rooms_import_only_lower_rooms(module):
    room = _room(module)
    assert room in ALLOWED, '%s is in no known room: add it to ALLOWED and ARCHITECTURE.md' % module
    for target in GRAPH[module]:
        target_room = _room(target)
        if target_room is None or target_room == room:
            continue
        assert target_room in ALLOWED[room], '%s (%s) imports %s (%s)' % (
            module, room, target, target_room)


@pytest.mark.parametrize('module', sorted(m for m in MODULES if _room(m)))
def test_ros_only_in_nodes_and_bags(module):
    ros = EXTERNAL[module] & ROS_TOP_LEVEL
    if _room(module) not in ROS_ROOMS:
        assert not ros, '%s imports %s: only %s may' % (module, sorted(ros), sorted(ROS_ROOMS))


def test_every_room_imports_without_ros():
    """The rooms below nodes/ import in a process where rclpy and the messages cannot load."""
    import subprocess
    import sys
    rooms = sorted(m for m in MODULES if _room(m) not in ROS_ROOMS and _room(m) is not None
                   and not m.endswith('__main__'))
    script = (
        'import sys\n'
        'class Block:\n'
        '    def find_spec(self, name, path=None, target=None):\n'
        '        if name.split(".")[0] in %r:\n'
        '            raise ImportError("blocked: " + name)\n'
        'sys.meta_path.insert(0, Block())\n'
        'import importlib\n'
        'for name in %r:\n'
        '    importlib.import_module(name)\n'
        'print("ok")\n') % (sorted(ROS_TOP_LEVEL), rooms)
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=120, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == 'ok'


def test_executables_match_setup_py():
    """processes.EXECUTABLE_MODULES and setup.py's console_scripts name the same executables and
    the same modules, and each module runs with ``python -m``."""
    text = open(os.path.join(ROOT, 'setup.py')).read()
    scripts = dict(re.findall(r"'(\w+) = ([\w.]+):main'", text))
    assert set(scripts) == set(EXECUTABLE_MODULES)
    for name, module in EXECUTABLE_MODULES.items():
        entry = scripts[name]
        assert entry == module or entry == module + '.cli', (name, entry, module)
        runnable = MODULES.get(module + '.__main__') or MODULES.get(module)
        assert runnable, module
        source = open(runnable).read()
        assert "__name__ == '__main__'" in source or runnable.endswith('__main__.py'), module

"""Static checks of launch/*.launch.py (the `launch` and `launch_ros` packages are not installed
here, so the files are parsed with `ast`, never imported): valid Python with
generate_launch_description(), every executable a console script of setup.py, every parameter
file present in config/, launch arguments declared before use, parameter names the nodes know."""
import ast
import glob
import os

import pytest

from robust_tracker.nodes.pioneer_sim_node import PARAMETER_SPECS
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAUNCH_DIR = os.path.join(REPO, 'launch')
CONFIG_DIR = os.path.join(REPO, 'config')
EXPECTED = ('tracking_sim.launch.py', 'leader_follower_sim.launch.py')
LAUNCH_FILES = sorted(set(EXPECTED) | {os.path.basename(p) for p in
                                       glob.glob(os.path.join(LAUNCH_DIR, '*.launch.py'))})
# parameter files of nodes written by other developers (the lead makes sure they land)
OTHERS = {'tracker_node.yaml': 'tracker_node', 'reference_publisher.yaml': 'reference_publisher',
          'leader_follower_node.yaml': 'leader_follower_node'}


def console_scripts():
    """{script name: 'module:function'} from setup.py's entry_points, read with ast."""
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as handle:
        tree = ast.parse(handle.read())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'entry_points':
            entry_points = ast.literal_eval(node.value)
            return dict(item.replace(' ', '').split('=', 1)
                        for item in entry_points['console_scripts'])
    raise AssertionError('setup.py declares no entry_points')


class LaunchFile:
    """What a launch file names, extracted from its syntax tree."""

    def __init__(self, name):
        self.name = name
        self.path = os.path.join(LAUNCH_DIR, name)
        with open(self.path, encoding='utf-8') as handle:
            self.source = handle.read()
        self.tree = ast.parse(self.source, filename=self.path)
        self.constants = {}
        for node in self.tree.body:          # module-level NAME = literal
            if isinstance(node, ast.Assign) and len(node.targets) == 1 \
                    and isinstance(node.targets[0], ast.Name):
                try:
                    self.constants[node.targets[0].id] = ast.literal_eval(node.value)
                except ValueError:
                    pass
        self.calls = [node for node in ast.walk(self.tree) if isinstance(node, ast.Call)]

    def value(self, node):
        """A literal or a module-level constant; raises ValueError for anything else."""
        if isinstance(node, ast.Name) and node.id in self.constants:
            return self.constants[node.id]
        return ast.literal_eval(node)

    def calls_to(self, func_name):
        def name_of(func):
            return func.id if isinstance(func, ast.Name) else getattr(func, 'attr', None)
        return [call for call in self.calls if name_of(call.func) == func_name]

    def keyword(self, call, name):
        for keyword in call.keywords:
            if keyword.arg == name:
                return keyword.value
        return None

    def nodes(self):
        """[(package, executable, call)] of every launch_ros Node(...)."""
        found = []
        for call in self.calls_to('Node'):
            executable = self.keyword(call, 'executable')
            package = self.keyword(call, 'package')
            assert executable is not None and package is not None, \
                '%s: Node(...) at line %d without package= and executable=' % (self.name, call.lineno)
            found.append((self.value(package), self.value(executable), call))
        return found

    def yaml_names(self):
        names = set()
        for node in ast.walk(self.tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and node.value.endswith('.yaml'):
                names.add(os.path.basename(node.value))
        return names

    def first_argument_of(self, func_name):
        names = []
        for call in self.calls_to(func_name):
            assert call.args, '%s: %s() at line %d without a name' % (self.name, func_name, call.lineno)
            names.append(self.value(call.args[0]))
        return names


@pytest.fixture(params=LAUNCH_FILES)
def launch_file(request):
    path = os.path.join(LAUNCH_DIR, request.param)
    assert os.path.isfile(path), 'launch/%s is missing' % request.param
    return LaunchFile(request.param)


def test_launch_file_is_valid_python_with_a_launch_description(launch_file):
    compile(launch_file.source, launch_file.path, 'exec')
    functions = [node.name for node in launch_file.tree.body if isinstance(node, ast.FunctionDef)]
    assert 'generate_launch_description' in functions
    imported = {alias.name for node in ast.walk(launch_file.tree) if isinstance(node, ast.ImportFrom)
                for alias in node.names}
    assert {'LaunchDescription', 'Node'} <= imported


def test_every_executable_is_a_console_script(launch_file):
    scripts = console_scripts()
    nodes = launch_file.nodes()
    assert nodes, '%s starts no node' % launch_file.name
    for package, executable, call in nodes:
        assert package == 'robust_tracker', '%s line %d: package %r' % (
            launch_file.name, call.lineno, package)
        assert executable in scripts, '%s line %d: executable %r is not a console script of ' \
            'setup.py (%s)' % (launch_file.name, call.lineno, executable, ', '.join(sorted(scripts)))


def test_every_parameter_file_exists_in_config(launch_file):
    names = launch_file.yaml_names()
    assert names, '%s names no parameter file' % launch_file.name
    missing = sorted(name for name in names if not os.path.isfile(os.path.join(CONFIG_DIR, name)))
    ours = [name for name in missing if name not in OTHERS]
    assert not ours, '%s names config files that do not exist: %s' % (launch_file.name, ours)
    assert not missing, (
        '%s names %s, which do not exist yet in config/: they are the parameter files of %s, '
        'written by other developers; the lead makes sure they land before this launch file is '
        'used' % (launch_file.name, ', '.join(missing), ', '.join(OTHERS[name] for name in missing)))


def test_parameter_files_are_taken_from_the_installed_share(launch_file):
    """Files are found with FindPackageShare('robust_tracker') + 'config', never a source path."""
    assert 'FindPackageShare' in launch_file.source
    for call in launch_file.calls_to('PathJoinSubstitution'):
        parts = call.args[0]
        assert isinstance(parts, ast.List) and isinstance(parts.elts[0], ast.Call)
        assert launch_file.value(parts.elts[0].args[0]) == 'robust_tracker'
        assert launch_file.value(parts.elts[1]) == 'config'


def test_launch_arguments_are_declared_and_used(launch_file):
    declared = launch_file.first_argument_of('DeclareLaunchArgument')
    used = set(launch_file.first_argument_of('LaunchConfiguration'))
    assert len(declared) == len(set(declared))
    assert used <= set(declared), 'undeclared launch arguments: %s' % sorted(used - set(declared))
    assert set(declared) <= used, 'declared but unused: %s' % sorted(set(declared) - used)
    for call in launch_file.calls_to('DeclareLaunchArgument'):
        default = launch_file.keyword(call, 'default_value')
        choices = launch_file.keyword(call, 'choices')
        assert default is not None, 'launch argument at line %d has no default' % call.lineno
        if choices is not None:
            choices_value = launch_file.value(choices.args[0]) if isinstance(choices, ast.Call) \
                else launch_file.value(choices)
            assert launch_file.value(default) in choices_value
    if 'TRAJECTORIES' in launch_file.constants:
        assert tuple(launch_file.constants['TRAJECTORIES']) == BUILTIN_TRAJECTORIES


def node_parameter_names(launch_file, call):
    """Keys of the dict literals in a Node's parameters=[...]."""
    parameters = launch_file.keyword(call, 'parameters')
    names = []
    if parameters is not None:
        for item in parameters.elts:
            if isinstance(item, ast.Dict):
                names += [launch_file.value(key) for key in item.keys]
    return names


def test_parameter_names_are_declared_by_the_nodes(launch_file):
    scripts = console_scripts()
    for _, executable, call in launch_file.nodes():
        names = node_parameter_names(launch_file, call)
        if executable == 'pioneer_sim_node':
            unknown = [name for name in names if name not in PARAMETER_SPECS]
            assert not unknown, 'pioneer_sim_node has no parameters %s' % unknown
            continue
        if not names:
            continue
        module = scripts[executable].split(':')[0]
        source = os.path.join(REPO, *module.split('.')) + '.py'
        assert os.path.isfile(source), (
            '%s sets parameters %s of %s, whose module %s does not exist yet (written by another '
            'developer)' % (launch_file.name, names, executable, module))
        with open(source, encoding='utf-8') as handle:
            strings = {node.value for node in ast.walk(ast.parse(handle.read()))
                       if isinstance(node, ast.Constant) and isinstance(node.value, str)}
        unknown = [name for name in names if name not in strings]
        assert not unknown, '%s: %s never mentions parameters %s' % (launch_file.name, module, unknown)


def test_tracking_sim_wiring():
    launch = LaunchFile('tracking_sim.launch.py')
    assert {exe for _, exe, _ in launch.nodes()} == {'pioneer_sim_node', 'tracker_node',
                                                     'reference_publisher'}
    defaults = {launch.value(call.args[0]): launch.value(launch.keyword(call, 'default_value'))
                for call in launch.calls_to('DeclareLaunchArgument')}
    assert defaults['trajectory'] == 'abrupt'
    assert {'pioneer_sim_node.yaml', 'tracker_node.yaml', 'reference_publisher.yaml'} \
        <= launch.yaml_names()


def test_leader_follower_sim_wiring():
    launch = LaunchFile('leader_follower_sim.launch.py')
    nodes = {exe: call for _, exe, call in launch.nodes()}
    assert set(nodes) == {'pioneer_sim_node', 'leader_follower_node', 'tracker_node'}
    sim = nodes['pioneer_sim_node']
    for item in launch.keyword(sim, 'parameters').elts:
        if isinstance(item, ast.Dict):
            values = {launch.value(k): v for k, v in zip(item.keys, item.values)}
            assert launch.value(values['leader_mode']) == 'trajectory'
    remaps = launch.keyword(nodes['tracker_node'], 'remappings')
    assert remaps is not None and launch.value(remaps.elts[0].elts[0]) == 'path'
    assert {'pioneer_sim_node.yaml', 'leader_follower_node.yaml', 'tracker_node.yaml'} \
        <= launch.yaml_names()

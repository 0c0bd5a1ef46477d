"""The documentation against the package: docs/nodes.md is what the executables say, and every
command README.md and docs/*.md name is one the package has.

A command is checked by its target, not by its arguments: ``ros2 run robust_tracker X`` must be
an executable (``processes.EXECUTABLE_MODULES``, which test_architecture ties to setup.py) whose
module's ``--help`` exits 0 (run with ``python -m``, not over DDS); ``ros2 launch robust_tracker
Y`` a file of ``launch/`` that parses and defines ``generate_launch_description``;
``python -m robust_tracker.Z`` a module whose ``--help`` exits 0; ``python bench/B.py`` a script
whose ``--help`` exits 0. Each ``--help`` runs once, a few at a time.
"""
import ast
import glob
import os
import re
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from robust_tracker.processes import EXECUTABLE_MODULES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = [os.path.join(ROOT, 'README.md')] + sorted(glob.glob(os.path.join(ROOT, 'docs', '*.md')))
GENERATOR = os.path.join(ROOT, 'docs', 'generate_nodes.py')
PATTERNS = {
    'run': re.compile(r'ros2 run robust_tracker ([A-Za-z_]\w*)'),
    'launch': re.compile(r'ros2 launch robust_tracker ([\w.]+)'),
    'module': re.compile(r'python3? -m (robust_tracker(?:\.\w+)*)'),
    'bench': re.compile(r'python3? (bench/\w+\.py)'),
}
HELP_TIMEOUT = 60   # s, one --help (the slowest imports the design: about 3 s)


def _documented():
    """{(kind, target): [file names that name it]}; a target with an all-capitals part
    (``NAME``) is a placeholder."""
    found = {}
    for path in DOCS:
        text = open(path, encoding='utf-8').read()
        for kind, pattern in PATTERNS.items():
            for target in pattern.findall(text):
                if any(re.fullmatch(r'[A-Z_]+', part) for part in re.split(r'[./]', target)):
                    continue
                found.setdefault((kind, target), []).append(os.path.relpath(path, ROOT))
    return found


DOCUMENTED = _documented()


def _help_command(kind, target):
    if kind == 'run':
        return [sys.executable, '-m', EXECUTABLE_MODULES[target], '--help']
    if kind == 'module':
        return [sys.executable, '-m', target, '--help']
    return [sys.executable, os.path.join(ROOT, target), '--help']


def _run_help(command):
    try:
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True,
                              timeout=HELP_TIMEOUT)
    except subprocess.TimeoutExpired:
        return None, 'no exit within %d s' % HELP_TIMEOUT
    return done.returncode, (done.stdout + done.stderr)[-1500:]


@pytest.fixture(scope='module')
def helps():
    """{(kind, target): (exit code, output tail)} of every documented --help, run 4 at a time."""
    wanted = [key for key in sorted(DOCUMENTED) if key[0] in ('module', 'bench')
              or (key[0] == 'run' and key[1] in EXECUTABLE_MODULES)]
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = pool.map(lambda key: _run_help(_help_command(*key)), wanted)
        return dict(zip(wanted, results))


def test_the_docs_name_commands_of_every_kind():
    """A guard against patterns that find nothing: the README and docs name commands of each
    kind, and the README names the two commands CI depends on."""
    kinds = {kind for kind, _ in DOCUMENTED}
    assert kinds == set(PATTERNS), kinds
    assert len(DOCUMENTED) >= 20, sorted(DOCUMENTED)
    readme = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    assert 'python3 run.py demo' in readme and 'python3 run.py test' in readme


@pytest.mark.parametrize('kind,target', sorted(DOCUMENTED), ids=lambda v: str(v))
def test_documented_command_exists(kind, target, helps):
    where = ', '.join(sorted(set(DOCUMENTED[(kind, target)])))
    if kind == 'launch':
        path = os.path.join(ROOT, 'launch', target)
        assert os.path.isfile(path), '%s names launch file %s, which launch/ lacks' % (where, target)
        tree = ast.parse(open(path).read(), path)
        functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
        assert 'generate_launch_description' in functions, '%s has no generate_launch_description' % target
        return
    if kind == 'run':
        assert target in EXECUTABLE_MODULES, (
            '%s names `ros2 run robust_tracker %s`, which is no executable of setup.py (%s)'
            % (where, target, ', '.join(sorted(EXECUTABLE_MODULES))))
    if kind == 'bench':
        assert os.path.isfile(os.path.join(ROOT, target)), '%s names %s, which does not exist' % (
            where, target)
    code, output = helps[(kind, target)]
    assert code == 0, '%s names %s %s: `%s` exited %s:\n%s' % (
        where, kind, target, ' '.join(_help_command(kind, target)[1:]), code, output)


def _check(doc):
    """(exit code, output) of the generator's --check on ``doc``. It takes about 8 s; once in a
    full-suite run it did not end within 120 s, so past that it is aborted with SIGABRT, which
    faulthandler turns into every thread's stack in the failure message."""
    process = subprocess.Popen([sys.executable, '-X', 'faulthandler', GENERATOR, '--check',
                                '--doc', doc], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    try:
        output, _ = process.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGABRT)
        output, _ = process.communicate(timeout=30)
        pytest.fail('docs/generate_nodes.py --check did not end within 120 s; its stacks:\n%s'
                    % output[-6000:])
    return process.returncode, output


def test_nodes_md_is_what_the_executables_declare():
    """docs/nodes.md's generated tables equal what the nodes' ParameterDescriptors, publishers,
    subscriptions and the tools' argparse options say now."""
    code, output = _check(os.path.join(ROOT, 'docs', 'nodes.md'))
    assert code == 0, 'docs/nodes.md is stale; regenerate it with `python docs/generate_nodes.py` ' \
        '(and describe any new topic in its "carries" cell):\n%s' % output[-4000:]


def test_a_stale_nodes_md_is_found(tmp_path):
    """The check fails on a copy whose parameter default and topic QoS are no longer true, and
    says how to regenerate it."""
    text = open(os.path.join(ROOT, 'docs', 'nodes.md'), encoding='utf-8').read()
    stale = text.replace('| `odom_timeout` | double | `0.5` |', '| `odom_timeout` | double | `0.7` |', 1)
    stale = stale.replace('reliable, transient local, keep last 1', 'reliable, volatile, keep last 1', 1)
    assert stale.count('`0.7`') > text.count('`0.7`')
    doc = tmp_path / 'nodes.md'
    doc.write_text(stale, encoding='utf-8')
    code, output = _check(str(doc))
    assert code == 1, output[-2000:]
    assert '-| `odom_timeout` | double | `0.7` |' in output
    assert 'python docs/generate_nodes.py' in output


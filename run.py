#!/usr/bin/env python3
"""Bootstrap: create or reuse .venv at the repository root, install the pinned set, then run.

    python3 run.py demo    the package's main job (see README)
    python3 run.py test    the whole test suite
"""
import hashlib
import os
import subprocess
import sys
import venv

ROOT = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(ROOT, '.venv')
PY = os.path.join(VENV, 'bin', 'python')
STAMP = os.path.join(VENV, '.robust_tracker-installed')
# The ROS 2 Jazzy `ros2` CLI and launch (pure-Python sources, not on PyPI), used by the tests that
# run `ros2 launch`, `ros2 param`, ... for real. Installed when present; the package never needs them.
ROS2_TOOLS = os.path.join(os.path.dirname(ROOT), 'shared', 'ros2-jazzy-tools')


def _requirements_digest():
    """What the install depends on: the pinned set, the package's setup files and, when present,
    the ROS 2 tools' installer (so a change to either reinstalls once)."""
    digest = hashlib.sha256()
    for name in ('requirements.txt', 'setup.py', 'setup.cfg'):
        with open(os.path.join(ROOT, name), 'rb') as handle:
            digest.update(handle.read())
    for name in ('install.sh', 'SOURCE.md'):
        path = os.path.join(ROS2_TOOLS, name)
        if os.path.isfile(path):
            with open(path, 'rb') as handle:
                digest.update(name.encode() + handle.read())
    return digest.hexdigest()


def ensure_venv():
    if sys.version_info < (3, 10):
        sys.exit('robust_tracker needs Python 3.10 or newer, this is %s' % sys.version.split()[0])
    if not os.path.exists(PY):
        print('[run] creating virtual environment %s' % VENV, flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    wanted = _requirements_digest()
    have = open(STAMP).read().strip() if os.path.exists(STAMP) else ''
    if have != wanted:
        print('[run] installing pinned requirements into .venv (first run takes a minute)', flush=True)
        subprocess.check_call([PY, '-m', 'pip', 'install', '--quiet', '--upgrade', 'pip'])
        subprocess.check_call([PY, '-m', 'pip', 'install', '--quiet',
                               '-r', os.path.join(ROOT, 'requirements.txt'), '-e', ROOT])
        installer = os.path.join(ROS2_TOOLS, 'install.sh')
        if os.path.isfile(installer):
            print('[run] installing the ROS 2 command-line tools from %s' % ROS2_TOOLS, flush=True)
            subprocess.check_call(['bash', installer, VENV])
        with open(STAMP, 'w') as handle:
            handle.write(wanted + '\n')


def main(argv):
    if len(argv) < 1 or argv[0] not in ('demo', 'test'):
        sys.exit(__doc__)
    ensure_venv()
    os.chdir(ROOT)
    if argv[0] == 'test':
        command = [PY, '-m', 'pytest'] + argv[1:]
    else:
        command = [PY, '-m', 'robust_tracker.demo'] + argv[1:]
    return subprocess.call(command)


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))

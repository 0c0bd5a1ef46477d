"""Comparing two controller files of the design script across machines.

Synthesis, balanced reduction and discretisation run through LAPACK, whose last digits depend on
the CPU and the BLAS kernels it picks, and a balanced realisation's states are defined only up to
sign: between two machines the shipped files differ by 1.7e-6 relative in most of their figures
and may carry a controller whose states have flipped signs. The closed-loop norm recomputed from
the near-optimal loop (a very fast controller pole) is the most sensitive figure: 3.9e-4 and
3.2e-3 relative in controller_robust.yaml and controller_robust_fast.yaml. Two files are the same
design when their text matches but for the numbers, the controller has the same input-output
behaviour (its Markov parameters D, CB, CAB, ... agree within ``RTOL``) and every other number
agrees within ``RTOL`` (``FIGURE_RTOL`` for those figures); a stale file after a change of the
design differs far more."""
import re

import numpy as np
import yaml

NUMBER = re.compile(r'[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?')
RTOL = 1e-3
FIGURE_RTOL = {'closed_loop_hinf_norm': 2e-2}


def _comments(text):
    return [line for line in text.splitlines() if line.lstrip().startswith('#')]


def markov_parameters(controller):
    """D, CB, CAB, ..., CA^(2n-1)B of a ``controller:`` mapping (flat row-major A, B, C, D)."""
    n, m, p = controller['states'], controller['inputs'], controller['outputs']
    a = np.reshape(controller['A'], (n, n))
    b = np.reshape(controller['B'], (n, m))
    c = np.reshape(controller['C'], (p, n))
    out, power = [np.reshape(controller['D'], (p, m))], b
    for _ in range(2 * n):
        out.append(c @ power)
        power = a @ power
    return np.array(out)


CONTROLLER_KEYS = ('A', 'B', 'C', 'D', 'states', 'inputs', 'outputs', 'sample_time')


def assert_same_controller(expected, actual, rtol=RTOL, where='controller'):
    """Two ``controller:`` mappings have the same size, sample time and input-output behaviour."""
    for key in ('states', 'inputs', 'outputs', 'sample_time'):
        assert expected[key] == actual[key], '%s.%s' % (where, key)
    want, got = markov_parameters(expected), markov_parameters(actual)
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * np.abs(want).max(),
                               err_msg='%s: input-output behaviour differs' % where)


def _compare(expected, actual, where, rtol):
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and sorted(expected) == sorted(actual), where
        if {'A', 'B', 'C', 'D', 'states'} <= set(expected):
            assert_same_controller(expected, actual, rtol, where)
            rest = set(expected) - set(CONTROLLER_KEYS)
        else:
            rest = set(expected)
        for key in sorted(rest):
            _compare(expected[key], actual[key], '%s.%s' % (where, key), FIGURE_RTOL.get(key, rtol))
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(expected) == len(actual), where
        for k, (x, y) in enumerate(zip(expected, actual)):
            _compare(x, y, '%s[%d]' % (where, k), rtol)
    elif isinstance(expected, float):
        assert isinstance(actual, (int, float)), where
        np.testing.assert_allclose(actual, expected, rtol=rtol, atol=1e-12, err_msg=where)
    else:
        assert expected == actual, where


def assert_same_design(expected, actual, rtol=RTOL, what='controller file'):
    """``expected`` and ``actual`` (texts of controller files) are the same design."""
    want, got = _comments(expected), _comments(actual)
    assert [NUMBER.sub('#', line) for line in want] == [NUMBER.sub('#', line) for line in got], \
        '%s: the comments differ' % what
    np.testing.assert_allclose([float(x) for line in got for x in NUMBER.findall(line)],
                               [float(x) for line in want for x in NUMBER.findall(line)],
                               rtol=rtol, err_msg='%s: numbers in the comments differ' % what)
    _compare(yaml.safe_load(expected), yaml.safe_load(actual), what, rtol)

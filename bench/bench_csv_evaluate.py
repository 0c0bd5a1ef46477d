"""How `python -m robust_tracker.evaluate --trajectory-file` scales with the CSV's rows: a straight
line at 0.2 m/s sampled every 1 ms (N rows = N ms of trajectory), the H-infinity tracker.

    .venv/bin/python bench/bench_csv_evaluate.py [--rows 100000 400000 1000000]

Prints, per size, the seconds spent reading the CSV and the whole evaluation (read, closed loop,
metrics); the metrics' projection of every sample onto the path used to compare each sample with
every segment (quadratic in the rows), now a k-d tree prunes the segments.
"""
import argparse
import contextlib
import io
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.evaluate.closed_loop import main as evaluate_main  # noqa: E402
from robust_tracker.reference.trajectories import load_csv  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rows', type=int, nargs='+', default=[100000, 400000, 1000000])
    options = parser.parse_args()
    print('%10s %12s %14s' % ('rows', 'load_csv [s]', 'evaluate [s]'))
    with tempfile.TemporaryDirectory() as directory:
        for rows in options.rows:
            path = os.path.join(directory, 'line_%d.csv' % rows)
            t = np.arange(rows) * 0.001
            with open(path, 'w') as handle:
                handle.write('t,x,y\n')
                handle.writelines('%r,%r,0.0\n' % (ti, 0.2 * ti) for ti in t.tolist())
            started = time.perf_counter()
            load_csv(path)
            loaded = time.perf_counter() - started
            started = time.perf_counter()
            with contextlib.redirect_stdout(io.StringIO()):
                code = evaluate_main(['--controller', 'hinf', '--trajectory-file', path, '--json'])
            evaluated = time.perf_counter() - started
            print('%10d %12.2f %14.2f%s' % (rows, loaded, evaluated,
                                            '' if code == 0 else '  (exit %d)' % code), flush=True)


if __name__ == '__main__':
    main()

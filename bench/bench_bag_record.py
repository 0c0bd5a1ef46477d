"""How fast bag_record records without loss: std_msgs/Float64 at fixed rates, and back-to-back
bursts, over Fast DDS on loopback (a separate publisher process; the recorder stopped by SIGINT
as soon as the publisher's messages are acknowledged).

    .venv/bin/python bench/bench_bag_record.py [--rates 1000 2000 5000 10000 20000] [--seconds 3]

Prints, per case, messages sent, messages in the bag and the longest gap in the numbering.

    .venv/bin/python bench/bench_bag_record.py --kill [--kill-rates 100 1000]
        [--flush-periods 1.0 0.2 0.1] [--runs 3] [--kill-after 4]

A recorder killed with SIGKILL while it records Float64 at each rate, with record.flush_period
(config/bags.yaml) set to each value for the run: the seconds of messages lost before the kill
(the kill time minus the publish time of the first message missing from the recovered bag;
median and worst of the runs, each killed at another moment), and what the flushes cost the
recorder while it records, from /proc between 1 s after the first message and the kill:
write() calls and bytes written per second, CPU time per second; and bag bytes per message.

Runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (default 71).
"""
import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from robust_tracker.bags.storage import BagReader  # noqa: E402

# Float64 numbered 0, 1, ... on /bench at RATE Hz (0: back to back), COUNT of them, publisher
# depth DEPTH, once a recorder matched; waits up to ACK s for acknowledgements, then prints
# {"elapsed": s, "times": [monotonic publish times]} (the clock the bench kills the recorder by).
PUBLISHER = textwrap.dedent('''
    import json, sys, time
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    rate, count, depth, ack = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
    rclpy.init()
    node = rclpy.create_node('bench_source')
    publisher = node.create_publisher(Float64, 'bench', QoSProfile(depth=depth))
    deadline = time.monotonic() + 20.0
    while publisher.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            sys.exit('no recorder')
        time.sleep(0.02)
    time.sleep(0.5)
    message = Float64()
    times = []
    start = time.monotonic()
    for i in range(count):
        if rate > 0:
            while time.monotonic() < start + i / rate:
                pass
        message.data = float(i)
        publisher.publish(message)
        times.append(time.monotonic())
    elapsed = time.monotonic() - start
    publisher.wait_for_all_acked(Duration(seconds=ack))
    print(json.dumps({'elapsed': elapsed, 'times': times}))
    node.destroy_node()
    rclpy.shutdown()
''')
# bag_record with record.flush_period replaced by argv[1] seconds for this run.
RECORDER_WITH_FLUSH_PERIOD = textwrap.dedent('''
    import sys
    from robust_tracker.bags import record, storage
    period, original = float(sys.argv[1]), storage.load_bag_settings
    def settings(path=None):
        values = original(path)
        values['record']['flush_period'] = period
        return values
    storage.load_bag_settings = settings
    sys.exit(record.main(['bag_record'] + sys.argv[2:]))
''')


def _proc_counters(pid):
    """(write calls, bytes written, CPU seconds) of process ``pid`` so far, from /proc."""
    with open('/proc/%d/io' % pid) as handle:
        io = dict(line.split(': ') for line in handle.read().splitlines())
    with open('/proc/%d/stat' % pid) as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    return int(io['syscw']), int(io['wchar']), cpu


def run_kill_case(directory, env, rate, flush_period, kill_after, run):
    """One recorder killed with SIGKILL ``kill_after`` s into a recording at ``rate`` Hz."""
    bag = os.path.join(directory, 'kill_%g_%g_%d' % (rate, flush_period, run))
    scripts = {}
    for name, text in (('source', PUBLISHER), ('recorder', RECORDER_WITH_FLUSH_PERIOD)):
        scripts[name] = os.path.join(directory, name + '.py')
        with open(scripts[name], 'w') as handle:
            handle.write(text)
    log = os.path.join(directory, 'recorder_%d.log' % run)
    with open(log, 'w') as out:
        recorder = subprocess.Popen(
            [sys.executable, scripts['recorder'], str(flush_period), '-o', bag, '--topics',
             '/bench', '--progress-period', '0'], env=env, stdout=out,
            stderr=subprocess.STDOUT, cwd=REPO)
    source = subprocess.Popen([sys.executable, scripts['source'], str(rate),
                               str(int(rate * (kill_after + 3))), '10', '1'],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        while 'subscribed to' not in open(log).read() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.5)                        # the source starts 0.5 s after it matched
        first, first_at = _proc_counters(recorder.pid), time.monotonic()
        time.sleep(kill_after - 1.0)
        last, last_at = _proc_counters(recorder.pid), time.monotonic()
        recorder.kill()
        killed_at = time.monotonic()
        recorder.wait(10)
        out, err = source.communicate(timeout=60)
    finally:
        for process in (recorder, source):
            if process.poll() is None:
                process.kill()
                process.wait()
    if source.returncode != 0:
        return None
    times = np.array(json.loads(out)['times'])
    with BagReader(bag) as reader:
        numbers = np.array([reader.deserialize('std_msgs/msg/Float64', data).data
                            for _, _, data in reader.messages()], dtype=int)
    sent = int(np.sum(times < killed_at))
    missing = np.setdiff1d(np.arange(sent), numbers)
    # steady recording: the counters' change between 1 s after the first message and the kill
    writes, written, cpu = (b - a for a, b in zip(first, last))
    span = last_at - first_at
    return {'lost_s': float(killed_at - times[missing[0]]) if missing.size else 0.0,
            'prefix': bool(np.array_equal(numbers, np.arange(numbers.size))),
            'writes_per_s': writes / span, 'bytes_per_s': written / span, 'cpu_per_s': cpu / span,
            'bag_bytes_per_message': os.path.getsize(os.path.join(
                bag, os.path.basename(bag) + '.mcap')) / max(1, numbers.size)}


def kill_main(options, env):
    random.seed(25)
    print('%-9s %-10s %14s %12s %12s %12s %12s %s' % (
        'rate', 'flush [s]', 'lost [s] med/max', 'write()/s', 'kB/s', 'CPU [%]',
        'bag B/msg', 'gapless'))
    with tempfile.TemporaryDirectory() as directory:
        for rate in options.kill_rates:
            for period in options.flush_periods:
                # the kill falls at a different phase of the flush timer in every run
                results = [run_kill_case(directory, env, rate, period,
                                         options.kill_after + random.uniform(0.0, 1.0), run)
                           for run in range(options.runs)]
                results = [r for r in results if r is not None]
                if not results:
                    print('%-9g %-10g publisher failed' % (rate, period))
                    continue
                lost = [r['lost_s'] for r in results]
                if options.verbose:
                    print('  lost [s]: %s' % ' '.join('%.3f' % value for value in lost))

                def mean(key):
                    return float(np.mean([r[key] for r in results]))
                print('%-9s %-10g %6.3f / %6.3f %12.1f %12.1f %12.2f %12.1f %s' % (
                    '%g Hz' % rate, period, float(np.median(lost)), max(lost),
                    mean('writes_per_s'), mean('bytes_per_s') / 1e3, 100 * mean('cpu_per_s'),
                    mean('bag_bytes_per_message'),
                    'yes' if all(r['prefix'] for r in results) else 'NO'), flush=True)


def run_case(directory, env, rate, count, depth):
    bag = os.path.join(directory, 'bag_%g_%d_%d' % (rate, count, depth))
    script = os.path.join(directory, 'publisher.py')
    with open(script, 'w') as handle:
        handle.write(PUBLISHER)
    with open(os.devnull, 'w') as null:
        recorder = subprocess.Popen(
            [sys.executable, '-m', 'robust_tracker.bags.record', '-o', bag, '--topics', '/bench',
             '--progress-period', '0'], env=env, stdout=null, stderr=null, cwd=REPO)
        try:
            source = subprocess.run([sys.executable, script, str(rate), str(count), str(depth),
                                     '10'], env=env, capture_output=True, text=True, timeout=300)
            recorder.send_signal(signal.SIGINT)
            code = recorder.wait(60)
        finally:
            if recorder.poll() is None:
                recorder.kill()
                recorder.wait()
    if source.returncode != 0:
        return None
    elapsed = json.loads(source.stdout)['elapsed']
    with BagReader(bag) as reader:
        numbers = np.array([reader.deserialize('std_msgs/msg/Float64', data).data
                            for _, _, data in reader.messages()], dtype=int)
    missing = np.setdiff1d(np.arange(count), numbers)
    return {'sent': count, 'kept': int(numbers.size), 'rate': count / elapsed if elapsed else 0.0,
            'missing_first': int(missing[0]) if missing.size else None, 'exit': code}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[1000, 2000, 5000, 10000, 20000])
    parser.add_argument('--seconds', type=float, default=3.0)
    parser.add_argument('--burst', type=int, default=5000)
    parser.add_argument('--kill', action='store_true',
                        help='SIGKILL the recorder instead: seconds lost and the flush cost')
    parser.add_argument('--kill-rates', type=float, nargs='+', default=[100, 1000])
    parser.add_argument('--flush-periods', type=float, nargs='+', default=[1.0, 0.2, 0.1])
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--kill-after', type=float, default=4.0)
    parser.add_argument('--verbose', action='store_true', help='--kill: every run\'s loss')
    options = parser.parse_args()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '71'), PYTHONUNBUFFERED='1')
    if options.kill:
        kill_main(options, env)
        return
    cases = [(rate, int(rate * options.seconds), 10) for rate in options.rates]
    cases += [(0, options.burst, 10), (0, options.burst, options.burst)]
    print('%-28s %8s %8s %10s %s' % ('case', 'sent', 'kept', 'rate [Hz]', 'first missing'))
    with tempfile.TemporaryDirectory() as directory:
        for rate, count, depth in cases:
            name = ('%g Hz, %g s' % (rate, count / rate) if rate else
                    'burst, publisher depth %d' % depth)
            result = run_case(directory, env, rate, count, depth)
            if result is None:
                print('%-28s publisher failed' % name)
                continue
            print('%-28s %8d %8d %10.0f %s' % (name, result['sent'], result['kept'], result['rate'],
                                               '-' if result['missing_first'] is None
                                               else result['missing_first']), flush=True)


if __name__ == '__main__':
    main()

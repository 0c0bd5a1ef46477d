"""How fast bag_record records without loss: std_msgs/Float64 at fixed rates, and back-to-back
bursts, over Fast DDS on loopback (a separate publisher process; the recorder stopped by SIGINT
as soon as the publisher's messages are acknowledged).

    .venv/bin/python bench/bench_bag_record.py [--rates 1000 2000 5000 10000 20000] [--seconds 3]

Prints, per case, messages sent, messages in the bag and the longest gap in the numbering.
Runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (default 71).
"""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import textwrap

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from robust_tracker.bags.storage import BagReader  # noqa: E402

PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    rate, count, depth = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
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
    start = time.monotonic()
    for i in range(count):
        if rate > 0:
            while time.monotonic() < start + i / rate:
                pass
        message.data = float(i)
        publisher.publish(message)
    elapsed = time.monotonic() - start
    publisher.wait_for_all_acked(Duration(seconds=10))
    print('%.6f' % elapsed)
    node.destroy_node()
    rclpy.shutdown()
''')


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
            source = subprocess.run([sys.executable, script, str(rate), str(count), str(depth)],
                                    env=env, capture_output=True, text=True, timeout=300)
            recorder.send_signal(signal.SIGINT)
            code = recorder.wait(60)
        finally:
            if recorder.poll() is None:
                recorder.kill()
                recorder.wait()
    if source.returncode != 0:
        return None
    elapsed = float(source.stdout.strip() or 'nan')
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
    options = parser.parse_args()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '71'), PYTHONUNBUFFERED='1')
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

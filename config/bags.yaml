# Numbers of the bag tools (robust_tracker/bags/): bag_record, bag_play.
bags:
  record:
    # Depth of each recording subscription's queue [messages]: how many messages DDS holds for
    # the recorder while its Python thread is busy. A burst larger than this between two takes is
    # dropped by the middleware (5,000 back-to-back messages need 5,000). Memory is only used
    # while messages wait (a 1.5 kB LaserScan x 10,000 = 15 MB per topic at worst).
    queue_depth: 10000
    # How often the pending mcap chunk is written out and flushed to the operating system [s]:
    # a recorder killed with SIGKILL loses the messages of the last period and what its executor
    # had not yet taken (bag_play / bag_report recover the rest). 0.1 s keeps the loss within
    # 0.25 s: 0.10 s at most in 5 kills each at 100 Hz and 1 kHz, against 0.85 s at 1.0 s and
    # 0.18 s at 0.2 s. It costs 10 (100 Hz) to 30 (1 kHz) write() calls a second instead of 3-5,
    # no more bytes written or CPU, and bags 9 % (100 Hz) and 1 % (1 kHz) larger: the per-chunk
    # indexes (bench/bench_bag_record.py --kill --runs 5 --flush-periods 1.0 0.2 0.1).
    flush_period: 0.1
    # Most messages taken from one topic's DDS queue per executor wake-up [messages]: after the
    # executor hands over one message the recorder drains the queue itself (one executor turn per
    # batch instead of per message), then yields to the other topics and timers.
    drain_batch: 500
    # At a clean stop (SIGINT, SIGTERM, --duration), how long the recorder goes on taking what DDS
    # already delivered to its queues before it closes the bag [s] (it stops earlier when they
    # are empty).
    stop_take_time: 2.0
  play:
    # How long the matched-subscriber picture must stay unchanged before playback starts [s].
    settle_time: 0.5
    # Upper bound on the wait for reliable deliveries to be acknowledged after the last message [s].
    ack_timeout: 3.0
    # How long stopping waits for the playback thread [s].
    stop_timeout: 5.0
    # Publisher queue depth of volatile topics [messages] (latched ones keep their recorded depth,
    # what a late subscriber gets): large enough that fast playback drops nothing.
    volatile_depth: 100

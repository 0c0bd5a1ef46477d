# Numbers of the bag tools (robust_tracker/bags/): bag_record, bag_play.
bags:
  record:
    # Depth of each recording subscription's queue [messages]: a burst larger than this between
    # two executor turns is dropped by the middleware.
    queue_depth: 1000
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

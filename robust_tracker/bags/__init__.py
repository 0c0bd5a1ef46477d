"""Bags: rosbag2 reading and writing (:mod:`.storage`, rosbags), ``bag_record``, ``bag_play``,
``bag_report`` and the replay of recorded scans through the leader tracker
(:mod:`.scan_replay`), the offline leader replay CLI (:mod:`.leader_replay`)."""

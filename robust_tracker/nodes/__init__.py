"""The ROS 2 nodes (one module per executable) and the message conversions
(:mod:`.conversions`). Thin wrappers: they convert messages and call the stages below."""

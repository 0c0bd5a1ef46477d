"""Leader perception (paper §6.1): scan segmentation (:mod:`.segmentation`), the static
background (:mod:`.background`), leader tracking (:mod:`.leader_tracker`) and the follower's
reference (:mod:`.follow_reference`), configured by :mod:`.config`. Plain numpy, no ROS."""

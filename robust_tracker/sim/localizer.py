"""A simulated localiser: the robot's pose in the map frame, as AMCL would estimate it.

The simulated world is the odom frame (exact odometry without noise); a localiser reports the
pose in a map frame whose map->odom transform is ``offset``, with Gaussian noise. pioneer_sim_node
publishes it on ``localization``; the offline navigation loop (robust_tracker.evaluate.navigation)
uses the same function. No rclpy.
"""
import numpy as np

from ..reference.angles import wrap_angle
from ..reference.frames import compose


def localization_pose(true_pose, offset, noise, rng):
    """The map pose of a robot at ``true_pose`` (world = odom frame): the map->odom transform
    ``offset`` composed with it, plus Gaussian noise of the standard deviations ``noise`` (x, y,
    theta) drawn from the numpy Generator ``rng`` (None: exact)."""
    x, y, theta = compose(offset, true_pose)
    if rng is not None and any(noise):
        dx, dy, dtheta = rng.normal(0.0, 1.0, 3) * np.asarray(noise, dtype=float)
        x, y, theta = x + dx, y + dy, wrap_angle(theta + dtheta)
    return x, y, theta

"""Angle arithmetic shared by every stage (reference, simulator, controllers, nodes)."""
import math


def wrap_angle(angle):
    """Angle wrapped to (-pi, pi]."""
    wrapped = math.fmod(angle + math.pi, 2.0 * math.pi)
    if wrapped <= 0.0:
        wrapped += 2.0 * math.pi
    return wrapped - math.pi

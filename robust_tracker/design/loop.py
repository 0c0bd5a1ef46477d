"""The sampled loop of Fig. 9: a zero-order-hold plant closed with the discrete K_rd (e = r - y),
its spectral radius, and the check a tracker applies to a controller file before it runs it.

Plain numpy (scipy's ``expm`` for the hold): the design's robust-stability grids
(:mod:`.synthesis`) and ``tracker_node``'s check of a controller file at configure and on a
run-time change (:func:`check_controller_loop`) compute the same loop here.
"""
import numpy as np

from ..config import ConfigError, load_controller_limits
from .model import linearize, with_actuator_lag, with_input_delay


def zoh_discretize(system, sample_time):
    """Zero-order-hold equivalent (Ad, Bd, Cd, Dd) of a continuous (A, B, C, D)."""
    from scipy.linalg import expm
    a, b, c, d = system
    n, m = a.shape[0], b.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a * sample_time, b * sample_time
    exponential = expm(block)
    return exponential[:n, :n], exponential[:n, n:], c.copy(), d.copy()


def discrete_loop_matrix(plant_d, controller_d):
    """State matrix of the sampled loop of Fig. 9 (e = r - y) for discrete plant and controller."""
    a_g, b_g, c_g, _ = plant_d
    a_k, b_k, c_k, d_k = controller_d
    return np.block([[a_g - b_g @ d_k @ c_g, b_g @ c_k], [-b_k @ c_g, a_k]])


def spectral_radius(plant_d, controller_d):
    """Spectral radius of the sampled loop of a discrete plant and K_rd; below 1 is stable."""
    return float(np.max(np.abs(np.linalg.eigvals(discrete_loop_matrix(plant_d, controller_d)))))


def nominal_plant(velocity, heading, lag, delay, pade_order):
    """(A, B, C, D) of eq. (1) linearised at speed ``velocity`` [m/s] and heading ``heading``
    [rad] (eq. 3, C = I3), behind the base's first-order velocity lag ``lag`` [s] and command
    delay ``delay`` [s] (Pade of ``pade_order``) on V and W; 0 leaves either out."""
    a, b = linearize(velocity, heading)
    system = (a, b, np.eye(3), np.zeros((3, 2)))
    if lag > 0.0:
        system = with_actuator_lag(system, lag)
    if delay > 0.0:
        system = with_input_delay(system, delay, pade_order)
    return system


def _speed_ranges(controller, source):
    """[(controller, (low, high) m/s)] to check: each K_rd of a speed schedule over its own
    verified range; a single K_rd over the range its file declares (the verified
    ``speed_range``, else its design family's ``design_speed_range``)."""
    members = getattr(controller, 'controllers', (controller,))
    ranges = []
    for member in members:
        speeds = member.speed_range or member.design_speed_range
        if speeds is None:
            raise ConfigError('%s: declares no speed range (design.plant_family_velocity_range '
                              'or design.robust_stability_velocity_range), so its loop with the '
                              'robot cannot be checked' % source)
        ranges.append((member, speeds))
    return ranges


def check_controller_loop(controller, lag, delay, source='<controller>', limits=None):
    """Check the sampled loop of ``controller`` (a ``DiscreteController`` or a
    ``ControllerSchedule``) with the nominal plant of a robot, before a tracker runs it.

    The plant is eq. (1) linearised at the controller's theta0 (eq. 7), behind the robot's
    velocity lag ``lag`` [s] and command delay ``delay`` [s] (Pade of ``loop_pade_order``),
    held over T0 and closed with K_rd. It is checked at ``loop_speed_points`` speeds over each
    declared speed range, with the base's V and W gains each at 1, 1 / g and g
    (g = ``loop_gain_margin``; config/controller_limits.yaml): every one of these loops must
    have a spectral radius below 1. Returns the worst radius; raises :class:`ConfigError` with
    one line: the worst nominal loop if one is unstable, else the worst loop within the margin.
    """
    limits = limits or load_controller_limits()
    margin = limits.loop_gain_margin
    gains = sorted({1.0, 1.0 / margin, margin})
    nominal, margined = (0.0, None), (0.0, None)
    for member, (low, high) in _speed_ranges(controller, source):
        for velocity in np.linspace(low, high, limits.loop_speed_points):
            plant_d = zoh_discretize(nominal_plant(velocity, member.operating_heading, lag,
                                                   delay, limits.loop_pade_order),
                                     member.sample_time)
            # an input gain diag(k_V, k_W) on the plant is the same loop as K_rd's outputs
            # scaled by it: one hold per speed serves every gain
            for k_v in gains:
                for k_w in gains:
                    scale = np.array([[k_v], [k_w]])
                    radius = spectral_radius(plant_d, (member.a, member.b, scale * member.c,
                                                       scale * member.d))
                    where = (radius, (velocity, low, high, k_v, k_w))
                    if k_v == k_w == 1.0:
                        nominal = max(nominal, where, key=lambda item: item[0])
                    margined = max(margined, where, key=lambda item: item[0])
    plant = 'the robot (velocity lag %g s, command delay %g s)' % (lag, delay)
    if not nominal[0] < 1.0:
        velocity, low, high, _, _ = nominal[1]
        raise ConfigError('%s: the sampled loop with %s is unstable: spectral radius %.4g >= 1 at '
                          'V = %.3g m/s (declared speeds %g-%g m/s)' % (
                              source, plant, nominal[0], velocity, low, high))
    if not margined[0] < 1.0:
        velocity, low, high, k_v, k_w = margined[1]
        raise ConfigError('%s: the sampled loop with %s is stable but without the gain margin x%g '
                          '(loop_gain_margin): spectral radius %.4g >= 1 at V = %.3g m/s '
                          '(declared speeds %g-%g m/s) with the V gain x%.3g and the W gain '
                          'x%.3g' % (source, plant, margin, margined[0], velocity, low, high,
                                     k_v, k_w))
    return margined[0]

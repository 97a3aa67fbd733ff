r"""Tone-wheel wheel-speed sensor: tooth edges time-stamped, speed by period measurement.

An ABS wheel-speed sensor sees the teeth of a toothed ring on the braked body (rim). The
electronics time-stamp every tooth edge; the speed is the tooth pitch divided by the time
between the last two edges (period measurement), held between edges:

.. math:: \hat\Omega(t_k) = \frac{p}{t_e - t_{e-1}}, \qquad p = 2\pi/N

with :math:`t_e \le t_k` the last edge before the sample. When no edge arrives, the wheel
has turned less than one pitch since :math:`t_e`, so its mean speed since then is below
:math:`p/(t_k - t_e)`; the reading decays as that bound once it is lower than the held
value, and reads 0 after ``edge_timeout`` without an edge (a locked wheel reads 0):

.. math:: \hat\Omega(t_k) = \frac{p}{\max(t_e - t_{e-1},\ t_k - t_e)}, \quad
          \hat\Omega = 0 \text{ if } t_k - t_e \ge T_{out}.

Edge times come from the plant steps: the rim angle :math:`\theta` is interpolated
linearly inside the step in which it passes the next tooth angle (exact for a constant
speed; for a decelerating wheel the time error is below :math:`h^2|\dot\Omega|/(8\Omega)`,
about 1e-8 s at h = 1e-4 s, 300 rad/s^2, 40 rad/s, against tooth periods of milliseconds).
A reading is the mean speed over the
last tooth interval, so it is the true speed at some instant of
:math:`[t_{e-1}, t_e]` (the midpoint for a constant deceleration): the lag is at most
:math:`t_k - t_{e-1}`, the time since the last edge (less than one tooth period) plus one
period; for a constant deceleration it lies between half a period and one and a half, one
on average.

The functions are plain numpy, compiled into the simulator (``register_jitable``); the
state of each wheel is one row of :class:`ToneState`.
"""

from __future__ import annotations

import math
from typing import Any

from numba.extending import register_jitable

from flatbrake.layout import Layout, Slot

__all__ = ["N_TONE_STATE", "TONE_STATE", "ToneState", "tone_wheel_edges", "tone_wheel_speed",
           "tone_wheel_start"]


#: Per-wheel state of the tone-wheel sensor.
TONE_STATE = Layout("tone-wheel state", [
    Slot("NEXT_EDGE", "rad", 0.0, "rim angle of the next tooth edge"),
    Slot("LAST_EDGE", "s", 0.0, "time of the last edge"),
    Slot("INTERVAL", "s", 0.0, "time between the last two edges; 0 if not known yet"),
    Slot("EDGES", "-", 0.0, "edges seen since t = 0"),
], enum="ToneState")
ToneState = TONE_STATE.index

N_TONE_STATE = TONE_STATE.size


@register_jitable
def tone_wheel_start(tw: Any, theta0: float, omega0: float, t0: float, pitch: float) -> None:
    """Initial sensor state: the wheel rolled at ``omega0`` (rad/s) before ``t0`` (s).

    The last edge is at the last tooth angle below ``theta0``, passed at
    ``t0 - (theta0 - k p)/omega0``; the interval before it is ``p/omega0``. A wheel at rest
    has no known interval (reads 0 until two edges have passed).
    """
    k = math.floor(theta0 / pitch)
    tw[ToneState.NEXT_EDGE] = (k + 1.0) * pitch
    tw[ToneState.EDGES] = 0.0
    if omega0 > 0.0:
        tw[ToneState.LAST_EDGE] = t0 - (theta0 - k * pitch) / omega0
        tw[ToneState.INTERVAL] = pitch / omega0
    else:
        tw[ToneState.LAST_EDGE] = t0
        tw[ToneState.INTERVAL] = 0.0


@register_jitable
def tone_wheel_edges(tw: Any, theta_a: float, theta_b: float, t_a: float, h: float, pitch: float) -> None:
    """Time-stamp the edges the rim passes while its angle goes from ``theta_a`` to ``theta_b``.

    The step runs from ``t_a`` for ``h`` seconds; the angle is interpolated linearly in it.
    The wheel never turns backwards (locked-wheel mode), so only forward passes count.
    """
    if theta_b <= theta_a:
        return
    while theta_b >= tw[ToneState.NEXT_EDGE]:
        t_e = t_a + h * (tw[ToneState.NEXT_EDGE] - theta_a) / (theta_b - theta_a)
        tw[ToneState.INTERVAL] = t_e - tw[ToneState.LAST_EDGE]
        tw[ToneState.LAST_EDGE] = t_e
        tw[ToneState.NEXT_EDGE] += pitch
        tw[ToneState.EDGES] += 1.0


@register_jitable
def tone_wheel_speed(tw: Any, t: float, pitch: float, timeout: float) -> float:
    """Wheel speed the sensor reports at time ``t`` (rad/s); see the module docstring."""
    interval = tw[ToneState.INTERVAL]
    since = t - tw[ToneState.LAST_EDGE]
    if interval <= 0.0 or since >= timeout:
        return 0.0
    return pitch / max(interval, since)

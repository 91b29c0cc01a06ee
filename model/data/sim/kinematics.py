"""SUMO's vehicle state -> the canonical one (centre position, CCW heading in radians).

SUMO reports the *front bumper* position and an angle in degrees *clockwise from north*
(``sumo_angle_to_heading`` converts it). Neither the angle nor a heading taken from the direction
of motion gives a usable body orientation:

- the angle jumps by several degrees in one step where a left-turn junction lane joins its
  successor;
- during a lane change SUMO moves a vehicle sideways at no less than 0.5 m/s however slowly it
  drives, even standing (LC2013's ``LC_RESOLUTION_SPEED_LAT``), so at crawling speed the
  direction of motion points up to 90 degrees off the road, and a centre placed half a length
  behind the front *along that direction* swings a 12 m truck's centre sideways by metres in a
  fraction of a second.

So the body is reconstructed from the path of the front bumper alone, the way a car's rear
axle trails its front (a kinematic bicycle): a point ``TRAIL_FRACTION`` of the length behind the
front (about the rear axle) is pulled along after it (a discrete tractrix). The heading is the
direction from that point to the front, and the centre lies half a length behind the front
along it, i.e. exactly ``front - length / 2 * (cos h, sin h)``. A car can only move sideways as
far as its steering allows while it rolls forward (``MAX_STEER``); SUMO's sideways motion beyond
that (a lane change while standing, the lateral reset at a junction) moves the whole body
sideways without turning it. So the body turns only as the front rolls, by at most
asin(front displacement / trail distance) per step, never abruptly; on a straight path it follows
in the front's track. Only the first SUMO angle is used, to place the trailing point at
insertion. Velocity is the central difference of the centre positions (so it carries the
lateral speed of lane changes).
"""

from __future__ import annotations

import math

import numpy as np

from model.transforms import finite_difference, wrap_angle

TRAIL_FRACTION = 0.6  # wheelbase / length of a passenger car (2.7 m / 4.6 m), trucks alike
MAX_STEER = math.radians(20.0)  # largest angle between the front's motion and the body axis


def sumo_angle_to_heading(angle_deg: np.ndarray | float) -> np.ndarray:
    """SUMO angle (degrees, clockwise from north) -> radians counter-clockwise from +x."""
    return wrap_angle(np.deg2rad(90.0 - np.asarray(angle_deg, dtype=np.float64)))


def front_to_centre(front_x: np.ndarray | float, front_y: np.ndarray | float,
                    heading: np.ndarray | float, length: float):
    """Centre: half a ``length`` behind the front bumper along ``heading`` (rad CCW from +x)."""
    half = 0.5 * length
    return front_x - half * np.cos(heading), front_y - half * np.sin(heading)


def body_heading(front_x: np.ndarray, front_y: np.ndarray, trail: float,
                 initial_heading: float) -> np.ndarray:
    """``[T]`` heading of a body whose trailing point follows its front at distance ``trail``.

    Each step, the part of the front's sideways displacement (across the body axis) beyond
    ``tan(MAX_STEER)`` times its displacement along the axis moves the trailing point with it
    (a slide); then the trailing point moves straight towards the new front position until it
    is ``trail`` behind it again (a rigid body dragged by its front).
    """
    n = front_x.shape[0]
    heading = np.empty(n)
    tan_steer = math.tan(MAX_STEER)
    fx, fy = float(front_x[0]), float(front_y[0])
    rx, ry = fx - trail * math.cos(initial_heading), fy - trail * math.sin(initial_heading)
    h = initial_heading
    for i in range(n):
        nx, ny = float(front_x[i]), float(front_y[i])
        ux, uy = math.cos(h), math.sin(h)
        dx, dy = nx - fx, ny - fy
        along, across = dx * ux + dy * uy, -dx * uy + dy * ux
        slide = math.copysign(max(abs(across) - tan_steer * abs(along), 0.0), across)
        rx, ry = rx - slide * uy, ry + slide * ux
        fx, fy = nx, ny
        ex, ey = fx - rx, fy - ry
        d = math.hypot(ex, ey)
        if d > 1e-9:
            h = math.atan2(ey, ex)
            rx, ry = fx - trail * ex / d, fy - trail * ey / d
        heading[i] = h
    return heading


def vehicle_kinematics(t: np.ndarray, front_x: np.ndarray, front_y: np.ndarray,
                       sumo_angle: np.ndarray, length: float) -> dict[str, np.ndarray]:
    """Centre, velocity and heading of one vehicle's recording.

    Args:
        t: ``[T]`` seconds, uniform step.
        front_x, front_y: ``[T]`` front bumper, metres.
        sumo_angle: ``[T]`` SUMO angle, degrees; only the first one is used.
        length: vehicle length, metres.
    Returns:
        ``x``, ``y``, ``vx``, ``vy``, ``heading`` ``[T]`` (centre, m/s, rad CCW from +x).
    """
    h0 = float(sumo_angle_to_heading(sumo_angle[0]))
    heading = body_heading(front_x, front_y, TRAIL_FRACTION * length, h0)
    x, y = front_to_centre(front_x, front_y, heading, length)
    return {"x": x, "y": y, "vx": finite_difference(t, x), "vy": finite_difference(t, y),
            "heading": heading}

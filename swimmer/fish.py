"""The three-link fish's coupling to the water: per-link hydrodynamic forces from the local flow.

MuJoCo's fluid model feels one global wind (``opt.wind``); a fish in a wake feels a different
water velocity at each link. So MuJoCo's own model is switched off (``opt.density =
opt.viscosity = 0``) and :class:`LinkForces` evaluates the formulas of its ellipsoid model
(MuJoCo's ``mj_viscousForces``: blunt and slender quadratic drag, angular drag, Kutta lift,
Magnus lift and Stokes drag, with each geom's compiled ``geom_fluid`` coefficients) on every
link's velocity *relative to the water at the link's centre*, then applies them through
``xfrc_applied`` before each physics step.

Limits of the model, deliberately: it is quasi-steady and local. The water velocity is sampled
at each link's centre (not integrated over the link), the fish does not disturb the wake it
swims in, and there is no added mass: MuJoCo keeps only the velocity-dependent part of the
added-mass forces (their acceleration part needs ``qacc``), and with that part alone a
three-link swimmer swims tail first; without it the same gait swims head first, as fish do,
so it is left out (the body's own inertia is that of water, density 1).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from flows.base import PARALLEL_POINTS, point_samplers

_EPS = 1e-15  # MuJoCo's mjMINVAL


class LinkForces:
    """MuJoCo's ellipsoid fluid forces on every geom with fluid interaction, evaluated on its
    velocity relative to the water (see the module notes).

    ``density`` and ``viscosity`` are the fluid's (density 1: the body's own, neutrally
    buoyant; viscosity 0: quadratic drag dominates at the Reynolds numbers of swimming fish).
    """

    def __init__(self, model, density: float = 1.0, viscosity: float = 0.0):
        if density < 0 or viscosity < 0:
            raise ValueError(f"fluid density and viscosity must be >= 0 (got {density}, "
                             f"{viscosity})")
        self.density, self.viscosity = float(density), float(viscosity)
        fluid = np.asarray(model.geom_fluid).reshape(model.ngeom, -1)
        self.geoms = np.flatnonzero(fluid[:, 0] > 0)
        if not self.geoms.size:
            raise ValueError("no geom interacts with the fluid (set fluidshape='ellipsoid')")
        self.bodies = np.asarray(model.geom_bodyid)[self.geoms]
        self.roots = np.asarray(model.body_rootid)[self.bodies]
        coef = fluid[self.geoms]
        self.interaction = coef[:, 0]
        self.blunt, self.slender, self.angular = coef[:, 1], coef[:, 2], coef[:, 3]
        self.kutta, self.magnus = coef[:, 4], coef[:, 5]
        s = np.asarray(model.geom_size)[self.geoms].astype(np.float64)
        self.size = s
        self.volume = 4.0 / 3.0 * np.pi * s.prod(axis=1)
        d_max, d_min = s.max(axis=1), s.min(axis=1)
        d_mid = s.sum(axis=1) - d_max - d_min
        self.area_max = np.pi * d_max * d_mid
        sphere = 2.0 / 3.0 * s.sum(axis=1)
        self.stokes_force = 3.0 * np.pi * sphere
        self.stokes_torque = np.pi * sphere**3
        i_max = 8.0 / 15.0 * np.pi * d_mid * d_max**4
        moments = np.stack([8.0 / 15.0 * np.pi * s[:, k]
                            * np.maximum(s[:, (k + 1) % 3], s[:, (k + 2) % 3]) ** 4
                            for k in range(3)], axis=1)
        self.angular_moment = self.angular[:, None] * moments + self.slender[:, None] * (
            i_max[:, None] - moments)

    def centres(self, data) -> np.ndarray:
        """World positions (n, 3) of the links' centres, where the water is sampled."""
        return np.asarray(data.geom_xpos)[self.geoms]

    def local_wrench(self, data, water: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Torques and forces (n, 3), in each geom's frame, for the world water velocity
        ``water`` (n, 3) at the geom centres."""
        torque, force = np.empty((self.geoms.size, 3)), np.empty((self.geoms.size, 3))
        _wrench(*self._state(data), np.ascontiguousarray(water, dtype=np.float64),
                *self._coefficients(), torque, force)
        return torque, force

    def apply(self, data, water: np.ndarray) -> None:
        """Write the forces for ``water`` (n, 3) into ``data.xfrc_applied`` (replacing it)."""
        torque, force = self.local_wrench(data, water)
        _apply(np.asarray(data.geom_xmat), np.asarray(data.geom_xpos),
               np.asarray(data.xipos), self.geoms, self.bodies, torque, force,
               data.xfrc_applied)

    def _state(self, data):
        return (np.asarray(data.geom_xmat), np.asarray(data.geom_xpos), np.asarray(data.cvel),
                np.asarray(data.subtree_com), self.geoms, self.bodies, self.roots)

    def _coefficients(self):
        return (self.size, self.interaction, self.blunt, self.slender, self.kutta, self.magnus,
                self.volume, self.area_max, self.stokes_force, self.stokes_torque,
                self.angular_moment, self.density, self.viscosity)


@nb.njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(cache=True)
def _wrench(xmat, xpos, cvel, subtree_com, geoms, bodies, roots, water, size, interaction,
            blunt, slender, kutta, magnus, volume, area_max, stokes_force, stokes_torque,
            angular_moment, rho, mu, torque, force):
    """The ellipsoid model's torque and force on each geom, in its frame (see LinkForces);
    scalar arithmetic throughout (no temporary arrays: this runs every physics step)."""
    for n in range(geoms.size):
        g, b, r = geoms[n], bodies[n], roots[n]
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        ax, ay, az = xpos[g, 0] - subtree_com[r, 0], xpos[g, 1] - subtree_com[r, 1], \
            xpos[g, 2] - subtree_com[r, 2]
        cx, cy, cz = _cross(wx, wy, wz, ax, ay, az)
        vx = cvel[b, 3] + cx - water[n, 0]
        vy = cvel[b, 4] + cy - water[n, 1]
        vz = cvel[b, 5] + cz - water[n, 2]
        m = xmat[g]  # row-major 3x3: local = R^T world
        w0 = m[0] * wx + m[3] * wy + m[6] * wz
        w1 = m[1] * wx + m[4] * wy + m[7] * wz
        w2 = m[2] * wx + m[5] * wy + m[8] * wz
        v0 = m[0] * vx + m[3] * vy + m[6] * vz
        v1 = m[1] * vx + m[4] * vy + m[7] * vz
        v2 = m[2] * vx + m[5] * vy + m[8] * vz
        s0, s1, s2 = size[n, 0], size[n, 1], size[n, 2]
        speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        inv = 1.0 / max(speed, _EPS)  # on the unit direction: scale-free, no clamp
        u0, u1, u2 = v0 * inv, v1 * inv, v2 * inv
        yz, zx, xy = s1 * s2, s2 * s0, s0 * s1
        denom = yz**4 * u0 * u0 + zx**4 * u1 * u1 + xy**4 * u2 * u2
        num = (yz * u0) ** 2 + (zx * u1) ** 2 + (xy * u2) ** 2
        area = math.pi * math.sqrt(denom / max(num, _EPS))
        k = kutta[n] * rho * num / max(denom, _EPS) * area
        c0, c1, c2 = _cross(yz * yz * u0, zx * zx * u1, xy * xy * u2, u0, u1, u2)
        l0, l1, l2 = _cross(k * c0, k * c1, k * c2, u0, u1, u2)
        mg = magnus[n] * rho * volume[n]
        g0, g1, g2 = _cross(w0, w1, w2, v0, v1, v2)
        drag = mu * stokes_force[n] + rho * speed * (area * blunt[n]
                                                     + slender[n] * (area_max[n] - area))
        m0, m1, m2 = (w0 * angular_moment[n, 0], w1 * angular_moment[n, 1],
                      w2 * angular_moment[n, 2])
        angular = mu * stokes_torque[n] + rho * math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        scale, speed2 = interaction[n], speed * speed
        torque[n, 0] = -scale * angular * w0
        torque[n, 1] = -scale * angular * w1
        torque[n, 2] = -scale * angular * w2
        force[n, 0] = scale * (l0 * speed2 + mg * g0 - drag * v0)
        force[n, 1] = scale * (l1 * speed2 + mg * g1 - drag * v1)
        force[n, 2] = scale * (l2 * speed2 + mg * g2 - drag * v2)


@nb.njit(cache=True)
def _apply(xmat, xpos, xipos, geoms, bodies, torque, force, xfrc):
    """Rotate each geom's wrench to the world and move it to its body's centre of mass."""
    xfrc[:] = 0.0
    for n in range(geoms.size):
        g, b = geoms[n], bodies[n]
        m = xmat[g]
        f0 = m[0] * force[n, 0] + m[1] * force[n, 1] + m[2] * force[n, 2]
        f1 = m[3] * force[n, 0] + m[4] * force[n, 1] + m[5] * force[n, 2]
        f2 = m[6] * force[n, 0] + m[7] * force[n, 1] + m[8] * force[n, 2]
        t0 = m[0] * torque[n, 0] + m[1] * torque[n, 1] + m[2] * torque[n, 2]
        t1 = m[3] * torque[n, 0] + m[4] * torque[n, 1] + m[5] * torque[n, 2]
        t2 = m[6] * torque[n, 0] + m[7] * torque[n, 1] + m[8] * torque[n, 2]
        a0, a1, a2 = _cross(xpos[g, 0] - xipos[b, 0], xpos[g, 1] - xipos[b, 1],
                            xpos[g, 2] - xipos[b, 2], f0, f1, f2)
        xfrc[b, 0] += f0
        xfrc[b, 1] += f1
        xfrc[b, 2] += f2
        xfrc[b, 3] += t0 + a0
        xfrc[b, 4] += t1 + a1
        xfrc[b, 5] += t2 + a2


class Gait:
    """The central pattern: joint targets ``amplitude sin(2 pi f t - j lag) + bias`` on the
    joints ``j = 0`` (neck), ``1`` (waist), the tail lagging the head (positive angles bend
    the body to the left on both joints, see the model)."""

    def __init__(self, amplitude: float = 0.5, frequency: float = 2.0,
                 lag: float = np.pi / 2):
        if not amplitude >= 0 or not frequency > 0:
            raise ValueError(f"gait amplitude must be >= 0 and frequency > 0 (got "
                             f"{amplitude}, {frequency})")
        self.amplitude, self.frequency, self.lag = float(amplitude), float(frequency), float(lag)

    def targets(self, t: float, bias: float | np.ndarray = 0.0) -> np.ndarray:
        """Targets (2,) for a scalar bias, (n, 2) for n biases."""
        phase = 2.0 * np.pi * self.frequency * t - self.lag * np.arange(2)
        return self.amplitude * np.sin(phase) + np.asarray(bias, dtype=np.float64)[..., None]


class BraitenbergGait:
    """A Braitenberg rule on joints: the gait for thrust plus a turning bias on both joints,
    ``sign K sgn(s)`` through a first-order low-pass of time constant ``tau`` (without it the
    bias chatters as body recoil carries the sensor back and forth across the reading's zero,
    and acts as an extra tail beat). ``sign`` +1 is excitatory (bend, and so turn, toward the
    side where the signal grows), -1 inhibitory. Gain: a bias of 0.5 on the default gait turns
    the fish at 0.31 rad per unit time, 0.8 at 0.44 (turning radius 0.55 L); at 0.5, 3 of 8
    starts in the traveling wave drifted out sideways, at 0.8 none."""

    def __init__(self, sign: int, gait: Gait | None = None, gain: float = 0.8,
                 tau: float = 0.1):
        if sign not in (-1, 1):
            raise ValueError(f"sign must be +1 (excitatory) or -1 (inhibitory) (got {sign})")
        self.sign, self.gait, self.gain, self.tau = sign, gait or Gait(), float(gain), float(tau)
        self.bias = 0.0

    def reset(self) -> None:
        self.bias = 0.0

    def __call__(self, reading: float | np.ndarray, t: float, dt: float) -> np.ndarray:
        """Joint targets at time ``t`` after a control step ``dt`` with sensor ``reading``
        (one fish, or an array of fish: targets (n, 2))."""
        target = self.sign * self.gain * np.sign(np.asarray(reading, dtype=np.float64))
        self.bias += (1.0 - np.exp(-dt / self.tau)) * (target - self.bias)
        return self.gait.targets(t, self.bias)


FORCINGS = ("disturbance", "full")


def water_velocity(field, points: np.ndarray, t: float | np.ndarray,
                   forcing: str = "disturbance") -> np.ndarray:
    """The water velocity (n, 3) that pushes a body at ``points`` (n, 2): the field's flow
    minus its free stream (``disturbance``: the water felt when the source moves through still
    water) or the flow itself (``full``); still water where the field has no flow."""
    out = np.zeros((points.shape[0], 3))
    if not field.has_flow:
        return out
    # the field's compiled sampler on one core, without the public API's input checks: this
    # runs every physics step on the few points of the links
    k = field.kernel
    _, flow_points = point_samplers(k.sample, k.flow, points.shape[0] >= PARALLEL_POINTS)
    times = np.broadcast_to(np.asarray(t, dtype=np.float64), points.shape[:1])
    velocity, _ = flow_points(k.params, k.data, np.ascontiguousarray(points[:, 0]),
                              np.ascontiguousarray(points[:, 1]), np.ascontiguousarray(times))
    out[:, :2] = velocity
    if forcing == "disturbance":
        out[:, 0] += getattr(field, "free_stream", 1.0)  # the stream runs toward -x
    return out

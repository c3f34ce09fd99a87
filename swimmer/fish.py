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


@nb.njit(cache=True)
def _wrench(xmat, xpos, cvel, subtree_com, geoms, bodies, roots, water, size, interaction,
            blunt, slender, kutta, magnus, volume, area_max, stokes_force, stokes_torque,
            angular_moment, rho, mu, torque, force):
    """The ellipsoid model's torque and force on each geom, in its frame (see LinkForces)."""
    for n in range(geoms.size):
        g, b, r = geoms[n], bodies[n], roots[n]
        w_world = cvel[b, :3]
        arm = xpos[g] - subtree_com[r]
        v_world = np.empty(3)
        v_world[0] = cvel[b, 3] + w_world[1] * arm[2] - w_world[2] * arm[1] - water[n, 0]
        v_world[1] = cvel[b, 4] + w_world[2] * arm[0] - w_world[0] * arm[2] - water[n, 1]
        v_world[2] = cvel[b, 5] + w_world[0] * arm[1] - w_world[1] * arm[0] - water[n, 2]
        w, v = np.zeros(3), np.zeros(3)
        for i in range(3):  # R^T: geom frame
            for j in range(3):
                w[i] += xmat[g, 3 * j + i] * w_world[j]
                v[i] += xmat[g, 3 * j + i] * v_world[j]
        s = size[n]
        speed = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
        u = v / max(speed, _EPS)  # on the unit direction: scale-free, no clamp at low speed
        yz, zx, xy = s[1] * s[2], s[2] * s[0], s[0] * s[1]
        denom = yz**4 * u[0] ** 2 + zx**4 * u[1] ** 2 + xy**4 * u[2] ** 2
        num = (yz * u[0]) ** 2 + (zx * u[1]) ** 2 + (xy * u[2]) ** 2
        area = math.pi * math.sqrt(denom / max(num, _EPS))
        normal = np.array([yz**2 * u[0], zx**2 * u[1], xy**2 * u[2]])
        circ = np.cross(normal, u) * (kutta[n] * rho * num / max(denom, _EPS) * area)
        lift = np.cross(circ, u) * speed**2 + np.cross(w, v) * (magnus[n] * rho * volume[n])
        drag = mu * stokes_force[n] + rho * speed * (area * blunt[n]
                                                     + slender[n] * (area_max[n] - area))
        moment = w * angular_moment[n]
        angular = mu * stokes_torque[n] + rho * math.sqrt(moment @ moment)
        for i in range(3):
            torque[n, i] = -interaction[n] * angular * w[i]
            force[n, i] = interaction[n] * (lift[i] - drag * v[i])


@nb.njit(cache=True)
def _apply(xmat, xpos, xipos, geoms, bodies, torque, force, xfrc):
    """Rotate each geom's wrench to the world and move it to its body's centre of mass."""
    xfrc[:] = 0.0
    for n in range(geoms.size):
        g, b = geoms[n], bodies[n]
        f, t = np.zeros(3), np.zeros(3)
        for i in range(3):
            for j in range(3):
                f[i] += xmat[g, 3 * i + j] * force[n, j]
                t[i] += xmat[g, 3 * i + j] * torque[n, j]
        t += np.cross(xpos[g] - xipos[b], f)
        xfrc[b, :3] += f
        xfrc[b, 3:] += t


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
    out[:, :2] = field.flow(points, t).velocity
    if forcing == "disturbance":
        out[:, 0] += getattr(field, "free_stream", 1.0)  # the stream runs toward -x
    return out

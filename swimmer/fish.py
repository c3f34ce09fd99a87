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

import functools
import math

import numba as nb
import numpy as np

from trailtrack.core.validation import choice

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
        bodies = np.asarray(model.geom_bodyid)[self.geoms]
        # per geom: its id, its body and the body's root (compiled code takes one array)
        self.index = np.column_stack([self.geoms, bodies, np.asarray(model.body_rootid)[bodies]])
        coef = fluid[self.geoms]
        interaction, blunt, slender, angular, kutta, magnus = coef[:, :6].T
        s = np.asarray(model.geom_size)[self.geoms].astype(np.float64)
        volume = 4.0 / 3.0 * np.pi * s.prod(axis=1)
        d_max, d_min = s.max(axis=1), s.min(axis=1)
        d_mid = s.sum(axis=1) - d_max - d_min
        area_max = np.pi * d_max * d_mid
        sphere = 2.0 / 3.0 * s.sum(axis=1)
        i_max = 8.0 / 15.0 * np.pi * d_mid * d_max**4
        moments = np.stack([8.0 / 15.0 * np.pi * s[:, k]
                            * np.maximum(s[:, (k + 1) % 3], s[:, (k + 2) % 3]) ** 4
                            for k in range(3)], axis=1)
        angular_moment = angular[:, None] * moments + slender[:, None] * (i_max[:, None] - moments)
        # the columns _geom_wrench reads, in its order
        self.coefficients = np.column_stack([
            s, interaction, blunt, slender, kutta, magnus, volume, area_max,
            3.0 * np.pi * sphere, np.pi * sphere**3, angular_moment])

    def centres(self, data) -> np.ndarray:
        """World positions (n, 3) of the links' centres, where the water is sampled."""
        return np.asarray(data.geom_xpos)[self.geoms]

    def local_wrench(self, data, water: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Torques and forces (n, 3), in each geom's frame, for the world water velocity
        ``water`` (n, 3) at the geom centres."""
        torque, force = np.empty((self.geoms.size, 3)), np.empty((self.geoms.size, 3))
        _wrench(*self._state(data), np.ascontiguousarray(water, dtype=np.float64),
                self.density, self.viscosity, torque, force)
        return torque, force

    def apply(self, data, water: np.ndarray) -> None:
        """Write the forces for ``water`` (n, 3) into ``data.xfrc_applied`` (replacing it)."""
        _apply(*self._state(data), np.asarray(data.xipos),
               np.ascontiguousarray(water, dtype=np.float64), self.density, self.viscosity,
               data.xfrc_applied)

    def _state(self, data):
        return (np.asarray(data.geom_xmat), np.asarray(data.geom_xpos), np.asarray(data.cvel),
                np.asarray(data.subtree_com), self.index, self.coefficients)


FORCINGS = ("disturbance", "full")


class FlowForcing:
    """The water of a field pushing the links: samples the flow at every link's centre and
    applies :class:`LinkForces` for it, in one compiled call per physics step.

    ``forcing`` picks the water: the field's flow minus its free stream (``disturbance``: the
    water felt when the source moves through still water) or the flow itself (``full``).
    Fields without a flow are still water.
    """

    def __init__(self, forces: LinkForces, field, forcing: str = "disturbance"):
        choice("forcing", forcing, FORCINGS)
        self.forces, self.field, self.forcing = forces, field, forcing
        self.stream = getattr(field, "free_stream", 1.0) if forcing == "disturbance" else 0.0
        self._still = np.zeros((forces.geoms.size, 3))
        self._times = np.zeros(forces.geoms.size)
        self._kernels = _forcing_kernels(field.kernel.velocity) if field.has_velocity else None

    def water(self, data, t: float | np.ndarray) -> np.ndarray:
        """The water velocity (n, 3) at the link centres at flow time(s) ``t``."""
        if self._kernels is None:
            return self._still.copy()
        self._times[:] = t
        k, water = self.field.kernel, np.zeros((self.forces.geoms.size, 3))
        self._kernels[0](k.params, k.data, self.stream, self._times, np.asarray(data.geom_xpos),
                         self.forces.index, water)
        return water

    def apply(self, data, t: float | np.ndarray) -> None:
        """Write the forces of the water at flow time(s) ``t`` (scalar, or one per link) into
        ``data.xfrc_applied``, from the current kinematics."""
        if self._kernels is None:
            self.forces.apply(data, self._still)
            return
        self._times[:] = t
        k, f = self.field.kernel, self.forces
        self._kernels[1](k.params, k.data, self.stream, self._times, *f._state(data),
                   np.asarray(data.xipos), f.density, f.viscosity, data.xfrc_applied)


@nb.njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(cache=True, inline="always")
def _to_local(m, x, y, z):
    """``R^T (x, y, z)`` for the row-major rotation ``m`` (9,): world to the frame."""
    return (m[0] * x + m[3] * y + m[6] * z, m[1] * x + m[4] * y + m[7] * z,
            m[2] * x + m[5] * y + m[8] * z)


@nb.njit(cache=True, inline="always")
def _to_world(m, x, y, z):
    """``R (x, y, z)``: the frame to the world."""
    return (m[0] * x + m[1] * y + m[2] * z, m[3] * x + m[4] * y + m[5] * z,
            m[6] * x + m[7] * y + m[8] * z)


@nb.njit(cache=True, inline="always")
def _geom_wrench(n, xmat, xpos, cvel, subtree_com, index, coef, water_x, water_y, water_z,
                 rho, mu):
    """The ellipsoid model's torque and force on geom ``n``, in its frame (see LinkForces);
    scalar arithmetic throughout (no temporary arrays: this runs every physics step)."""
    g, b, r = index[n, 0], index[n, 1], index[n, 2]
    wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
    ax, ay, az = xpos[g, 0] - subtree_com[r, 0], xpos[g, 1] - subtree_com[r, 1], \
        xpos[g, 2] - subtree_com[r, 2]
    cx, cy, cz = _cross(wx, wy, wz, ax, ay, az)
    vx = cvel[b, 3] + cx - water_x
    vy = cvel[b, 4] + cy - water_y
    vz = cvel[b, 5] + cz - water_z
    m = xmat[g]
    w0, w1, w2 = _to_local(m, wx, wy, wz)
    v0, v1, v2 = _to_local(m, vx, vy, vz)
    c = coef[n]
    s0, s1, s2 = c[0], c[1], c[2]
    interaction, blunt, slender, kutta, magnus = c[3], c[4], c[5], c[6], c[7]
    volume, area_max, stokes_force, stokes_torque = c[8], c[9], c[10], c[11]
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    inv = 1.0 / max(speed, _EPS)  # on the unit direction: scale-free, no clamp
    u0, u1, u2 = v0 * inv, v1 * inv, v2 * inv
    yz, zx, xy = s1 * s2, s2 * s0, s0 * s1
    denom = yz**4 * u0 * u0 + zx**4 * u1 * u1 + xy**4 * u2 * u2
    num = (yz * u0) ** 2 + (zx * u1) ** 2 + (xy * u2) ** 2
    area = math.pi * math.sqrt(denom / max(num, _EPS))
    k = kutta * rho * num / max(denom, _EPS) * area
    c0, c1, c2 = _cross(yz * yz * u0, zx * zx * u1, xy * xy * u2, u0, u1, u2)
    l0, l1, l2 = _cross(k * c0, k * c1, k * c2, u0, u1, u2)
    mg = magnus * rho * volume
    g0, g1, g2 = _cross(w0, w1, w2, v0, v1, v2)
    drag = mu * stokes_force + rho * speed * (area * blunt + slender * (area_max - area))
    m0, m1, m2 = w0 * c[12], w1 * c[13], w2 * c[14]
    angular = mu * stokes_torque + rho * math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    speed2 = speed * speed
    return (-interaction * angular * w0, -interaction * angular * w1,
            -interaction * angular * w2,
            interaction * (l0 * speed2 + mg * g0 - drag * v0),
            interaction * (l1 * speed2 + mg * g1 - drag * v1),
            interaction * (l2 * speed2 + mg * g2 - drag * v2))


@nb.njit(cache=True, inline="always")
def _add_to_body(n, xmat, xpos, xipos, index, t0, t1, t2, f0, f1, f2, xfrc):
    """Rotate geom ``n``'s wrench to the world and add it at its body's centre of mass."""
    g, b = index[n, 0], index[n, 1]
    m = xmat[g]
    wf0, wf1, wf2 = _to_world(m, f0, f1, f2)
    wt0, wt1, wt2 = _to_world(m, t0, t1, t2)
    a0, a1, a2 = _cross(xpos[g, 0] - xipos[b, 0], xpos[g, 1] - xipos[b, 1],
                        xpos[g, 2] - xipos[b, 2], wf0, wf1, wf2)
    xfrc[b, 0] += wf0
    xfrc[b, 1] += wf1
    xfrc[b, 2] += wf2
    xfrc[b, 3] += wt0 + a0
    xfrc[b, 4] += wt1 + a1
    xfrc[b, 5] += wt2 + a2


@nb.njit(cache=True)
def _wrench(xmat, xpos, cvel, subtree_com, index, coef, water, rho, mu, torque, force):
    for n in range(index.shape[0]):
        t0, t1, t2, f0, f1, f2 = _geom_wrench(n, xmat, xpos, cvel, subtree_com, index, coef,
                                              water[n, 0], water[n, 1], water[n, 2], rho, mu)
        torque[n, 0], torque[n, 1], torque[n, 2] = t0, t1, t2
        force[n, 0], force[n, 1], force[n, 2] = f0, f1, f2


@nb.njit(cache=True)
def _apply(xmat, xpos, cvel, subtree_com, index, coef, xipos, water, rho, mu, xfrc):
    xfrc[:] = 0.0
    for n in range(index.shape[0]):
        t0, t1, t2, f0, f1, f2 = _geom_wrench(n, xmat, xpos, cvel, subtree_com, index, coef,
                                              water[n, 0], water[n, 1], water[n, 2], rho, mu)
        _add_to_body(n, xmat, xpos, xipos, index, t0, t1, t2, f0, f1, f2, xfrc)


@functools.cache
def _forcing_kernels(velocity):
    """``(water, step)`` of :mod:`swimmer.forcing_kernels` bound to one field's velocity
    function (cached on disk; see :func:`flows.base.point_samplers`): the water at every link
    centre, and its forces into ``xfrc``."""
    from trailtrack.core.compiled import bound_module

    kernels = bound_module("trailtrack.swimmer.forcing_kernels", velocity=velocity)
    return kernels.water, kernels.step


class Gait:
    """The central pattern: joint targets ``amplitude sin(2 pi f t - j lag) + bias`` on
    ``joints`` joints ``j = 0, 1, ...`` from head to tail (the three-link fish's: 0 neck,
    1 waist), each lagging the one ahead of it by ``lag``, so that the wave runs to the tail
    (positive angles bend the body to the left on every joint, see the models)."""

    def __init__(self, amplitude: float = 0.5, frequency: float = 2.0,
                 lag: float = np.pi / 2, joints: int = 2):
        if not amplitude >= 0 or not frequency > 0:
            raise ValueError(f"gait amplitude must be >= 0 and frequency > 0 (got "
                             f"{amplitude}, {frequency})")
        if int(joints) != joints or joints < 1:
            raise ValueError(f"a gait drives a whole number of joints >= 1 (got {joints})")
        self.amplitude, self.frequency, self.lag = float(amplitude), float(frequency), float(lag)
        self.joints = int(joints)

    def targets(self, t: float, bias: float | np.ndarray = 0.0) -> np.ndarray:
        """Targets (joints,) for a scalar bias, (n, joints) for n biases."""
        phase = 2.0 * np.pi * self.frequency * t - self.lag * np.arange(self.joints)
        return self.amplitude * np.sin(phase) + np.asarray(bias, dtype=np.float64)[..., None]


class BraitenbergGait:
    """A Braitenberg rule on joints: the gait for thrust plus a turning bias on all joints,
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
        (one fish, or an array of fish: targets (n, joints))."""
        target = self.sign * self.gain * np.sign(np.asarray(reading, dtype=np.float64))
        self.bias += (1.0 - np.exp(-dt / self.tau)) * (target - self.bias)
        return self.gait.targets(t, self.bias)


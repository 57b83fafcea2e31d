"""Sliding mode control (paper section 3) and its fuzzy-adapted form (section 4).

Per axis i, with e1, e2 the body-frame errors of :func:`station.control.errors.axis_errors`:

    s = C e1 + e2                                          (eq 19)
    ds/dt = -eps sw(s) - k s                               (eq 20, sw = sgn | sat | tanh)
    u = -(alpha - xdd_d) - eps sw(s) - k s - C e2          (eq 21)
    F = E u                                                (eq 13)

SMC uses a fixed k; FSMC sets k = k_min + (k_max - k_min) adapt_gain(e1 slope_e, e2 slope_de)
per axis. An optional per-axis force limit clips F to +-force_limit (N, N m), so a huge error
(a new far waypoint, a bad estimate) does not ask the thrusters for kilonewtons; u is then
reported as the clipped F / E. Axes without a limit carry +inf.

Integral action (optional per axis, ``ki`` > 0): a PI reaching law on the same surface,

    u = -(alpha - xdd_d) - eps sw(s) - k s - ki z - C e2,     dz/dt = s

so with a constant unmodelled force d (a current, a wrong net buoyancy, less drag than the
file) the closed loop ds/dt = -k s - ki z + d/E settles at s = 0, hence e1 = 0 (the plain law
settles at s = d / (E k), an offset of d / (E k C) in position). ki is in 1/s^2; z in the units
of s times seconds (m, rad). Anti-windup:

- z is bounded so that the integral's force |E ki z| <= integral_limit (N, N m);
- conditional integration: z is not advanced where the unclipped force is beyond force_limit
  and integrating would push it further out;
- bumpless: z starts at 0 when the controller is built or :meth:`reset` (on arming), and is
  kept across mission changes and holds (the disturbance it has learnt is still there).

Disturbance observer (optional per axis, ``dob_bandwidth_rad_s`` L > 0, rad/s), the alternative to
the integral surface (measured against it in docs/results.md): a first-order observer on the
nominal model E dx/dt = F_vis(x) + F + d, without differentiating the measured velocity x,

    d_hat = q + L E x,     dq/dt = -L (q + F_vis(x) + F + L E x)

so that d(d_hat)/dt = L (d - d_hat): d_hat is d low-passed at L. The law subtracts it,
F = clip(E u - d_hat), with F the force actually commanded (after the clip) fed back into the
observer, so a saturated axis does not wind it up; |d_hat| <= integral_limit; q is stepped
exactly for a held input (q <- a q - (1 - a)(F_vis + F + L E x), a = exp(-L dt)), starts so
that d_hat = 0 at the first step and restarts on :meth:`reset`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drivers.positional import positional_maker
from station.control.errors import TWO_PI, axis_errors
from station.control.fuzzy import adapt_saturated_floats, adapt_saturated_gain, normalise
from station.control.model import NominalModel, alpha, f_vis
from station.control.switching import AxisSwitching
from station.control.types import AxisOutput, AxisReference, AxisState


def _axis_array(values: object, name: str, *, positive: bool = False, allow_inf: bool = False) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.shape != (4,):
        raise ValueError(f"{name}: expected 4 values (surge, sway, heave, yaw), got shape {array.shape}")
    if np.any(np.isnan(array)) or (not allow_inf and not np.all(np.isfinite(array))):
        raise ValueError(f"{name}: expected finite numbers, got {array.tolist()}")
    if positive and np.any(array <= 0.0):
        raise ValueError(f"{name}: expected every value > 0, got {array.tolist()}")
    if not positive and np.any(array < 0.0):
        raise ValueError(f"{name}: expected every value >= 0, got {array.tolist()}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, slots=True)
class SlidingGains:
    """Surface and reaching-law gains shared by SMC and FSMC, (4,) arrays over the axes.

    c: surface slope C (1/s), > 0. eps: constant reaching rate (m/s^2, rad/s^2), >= 0.
    switching: sw(s) per axis. force_limit: |F| bound (N, N m), +inf for none.
    """

    c: np.ndarray
    eps: np.ndarray
    switching: AxisSwitching
    force_limit: np.ndarray = field(default_factory=lambda: np.full(4, np.inf))
    ki: np.ndarray = field(default_factory=lambda: np.zeros(4))
    integral_limit: np.ndarray = field(default_factory=lambda: np.full(4, np.inf))
    dob_bandwidth_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(4))  # rad/s, 0: no observer
    force_floor: np.ndarray = field(init=False, repr=False, compare=False)  # -force_limit

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", _axis_array(self.c, "c", positive=True))
        object.__setattr__(self, "eps", _axis_array(self.eps, "eps"))
        object.__setattr__(self, "ki", _axis_array(self.ki, "ki"))
        object.__setattr__(self, "dob_bandwidth_rad_s", _axis_array(self.dob_bandwidth_rad_s, "dob_bandwidth_rad_s"))
        object.__setattr__(
            self, "integral_limit", _axis_array(self.integral_limit, "integral_limit", positive=True, allow_inf=True)
        )
        limit = _axis_array(self.force_limit, "force_limit", positive=True, allow_inf=True)
        object.__setattr__(self, "force_limit", limit)
        floor = -limit
        floor.flags.writeable = False
        object.__setattr__(self, "force_floor", floor)

    @property
    def integrating(self) -> bool:
        return bool(np.any(self.ki > 0.0))

    @property
    def observing(self) -> bool:
        return bool(np.any(self.dob_bandwidth_rad_s > 0.0))

    def integral_bound(self, inertia: np.ndarray) -> np.ndarray:
        """Bound on |z| per axis: integral_limit / (E ki); 0 where ki = 0 (no integral)."""
        on = self.ki > 0.0
        return np.where(on, self.integral_limit / (inertia * np.where(on, self.ki, 1.0)), 0.0)


@dataclass(frozen=True, slots=True)
class FixedGain:
    """Conventional SMC: the reaching-law gain k (1/s), > 0 per axis."""

    k: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", _axis_array(self.k, "k", positive=True))


@dataclass(frozen=True, slots=True)
class FuzzyGain:
    """FSMC: k = k_min + (k_max - k_min) k_norm, k_norm from the fuzzy adapter.

    k_min, k_max: 1/s, 0 < k_min <= k_max. slope_e: 1/m (1/rad for yaw), slope_de: s/m
    (s/rad): the normalisation slopes of e1 and e2 before the adapter's saturation.
    """

    k_min: np.ndarray
    k_max: np.ndarray
    slope_e: np.ndarray
    slope_de: np.ndarray

    def __post_init__(self) -> None:
        for name in ("k_min", "k_max", "slope_e", "slope_de"):
            object.__setattr__(self, name, _axis_array(getattr(self, name), name, positive=True))
        if np.any(self.k_min > self.k_max):
            raise ValueError(f"k_min: expected k_min <= k_max per axis, got {self.k_min} > {self.k_max}")

    def gain(self, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        """Reaching-law gain k (..., 4) for the current errors (paper section 4)."""
        k_norm = adapt_saturated_gain(normalise(e1, self.slope_e), normalise(e2, self.slope_de))
        return self.k_min + (self.k_max - self.k_min) * k_norm


def sliding_mode_step(
    model: NominalModel,
    gains: SlidingGains,
    k: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    xdd_d_body: np.ndarray,
    velocity: np.ndarray,
    integral: np.ndarray | None = None,
    disturbance: np.ndarray | None = None,
) -> AxisOutput:
    """One evaluation of the law (eqs 19-21, 13), vectorised over (..., 4).

    velocity is the measured body velocity [u, v, w, r] that alpha is evaluated at; k is
    the reaching-law gain per axis (fixed or fuzzy); ``integral`` the integral z of s (m, rad)
    when the law has integral action (see the module docstring), else None; ``disturbance``
    the observer's estimate d_hat (N, N m) subtracted from the force, else None.
    """
    s = gains.c * e1 + e2  # eq 19
    reaching = -gains.eps * gains.switching(s) - k * s  # eq 20
    if integral is not None:
        reaching = reaching - gains.ki * integral
    u = (xdd_d_body - alpha(model, velocity)) + reaching - gains.c * e2  # eq 21
    wanted = model.inertia * u if disturbance is None else model.inertia * u - disturbance
    force = np.minimum(np.maximum(wanted, gains.force_floor), gains.force_limit)  # eq 13, clipped
    if np.shape(k) != s.shape:
        k = np.broadcast_to(k, s.shape)
    return AxisOutput(e1=e1, e2=e2, s=s, k=k, u=force / model.inertia, force=force)


def advance_integral(
    gains: SlidingGains, bound: np.ndarray, integral: np.ndarray, out: AxisOutput, dt_s: float
) -> np.ndarray:
    """z after one step of dt_s (s): z + s dt, frozen where the force is at its limit and
    integrating would push it further out, bounded by ``bound``; a new array."""
    # the integral's force is -E ki z: growing z along s pushes the force towards -sign(s)
    at_limit = (out.force >= gains.force_limit) | (out.force <= gains.force_floor)
    winding = at_limit & (np.sign(out.force) == -np.sign(out.s))
    candidate = np.where(winding, integral, integral + out.s * dt_s)
    candidate = np.where(np.isfinite(candidate), candidate, 0.0)
    return np.minimum(np.maximum(candidate, -bound), bound)


class _SlidingLaw(ABC):
    """What SMC and FSMC share: the law, its integral state and the reset.

    One vehicle (state arrays of shape (4,)) takes :meth:`_update_one`, the same law in
    Python floats: every operation of :func:`axis_errors`, :func:`sliding_mode_step` and
    :func:`advance_integral` on the four axes, one by one and in the same order, so the
    same bits (tests/station/control/test_one_vehicle_floats.py); a numpy call on a
    4-element array costs more than its arithmetic. A batch takes the array form."""

    def __init__(self, model: NominalModel, gains: SlidingGains) -> None:
        self.model = model
        self.gains = gains
        self._bound = gains.integral_bound(model.inertia)
        self._integral: np.ndarray | None = None
        self._floats: _LawFloats | None = None
        self._observer: DisturbanceObserver | None = DisturbanceObserver(model, gains) if gains.observing else None

    @property
    def integral(self) -> np.ndarray | None:
        """Integral z of s per axis (m, rad), None before the first step or without ki."""
        return self._integral

    @abstractmethod
    def _gain(self, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        """The reaching gain k per axis (1/s): fixed (SMC) or fuzzy-adapted (FSMC)."""

    def _gain_floats(self, e1: list[float], e2: list[float]) -> list[float] | np.ndarray:
        """:meth:`_gain` for one vehicle, floats in (the same bits as the array form)."""
        return self._gain(np.array(e1), np.array(e2))

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        """One step of length dt_s (s): the time since the previous step (integral only)."""
        if self._observer is None and _one_vehicle(state.position):  # a law the float path knows
            return self._update_one(state, ref, dt_s)
        e1, e2, xdd_d = axis_errors(state, ref)
        k = self._gain(e1, e2)
        if self._observer is not None:
            return self._observed(state, k, e1, e2, xdd_d, dt_s)
        if not self.gains.integrating:
            return sliding_mode_step(self.model, self.gains, k, e1, e2, xdd_d, state.velocity)
        z = self._integral
        if z is None or z.shape != e1.shape:
            z = np.zeros_like(e1)
        out = sliding_mode_step(self.model, self.gains, k, e1, e2, xdd_d, state.velocity, z)
        self._integral = advance_integral(self.gains, self._bound, z, out, dt_s)
        return out

    def _constants(self) -> _LawFloats:
        f = self._floats
        if f is None or f.gains is not self.gains or f.model is not self.model:
            f = self._floats = _LawFloats(self.model, self.gains, self._bound)
        return f

    def _update_one(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        f = self._constants()
        # axis_errors
        pn, pe, pd, psi = _floats(state.position)
        rn, re, rd, rpsi = _floats(ref.position)
        vn, ve, vd, vpsi = _floats(ref.velocity)
        an, ae, ad, apsi = _floats(ref.acceleration)
        u0, u1, u2, u3 = vel = _floats(state.velocity)
        c, s_ = math.cos(psi), math.sin(psi)
        north, east = pn - rn, pe - re
        wrapped = math.pi - (math.pi - (psi - rpsi)) % TWO_PI
        wrapped = wrapped + (TWO_PI if wrapped <= -math.pi else 0.0)
        e1 = [c * north + s_ * east, c * east - s_ * north, pd - rd, wrapped]
        e2 = [u0 - (c * vn + s_ * ve), u1 - (c * ve - s_ * vn), u2 - vd, u3 - vpsi]
        xdd = (c * an + s_ * ae, c * ae - s_ * an, ad, apsi)
        k = self._gain_floats(e1, e2)
        k_list = k if isinstance(k, list) else k.tolist()
        # alpha(model, velocity) = f_vis / E
        inertia = f.inertia
        fv = [lin * x + quad * x * abs(x) for lin, quad, x in zip(f.lin, f.quad, vel)]
        if f.net != 0.0:
            fv[2] += f.net
        if f.coriolis:
            eu, ev = inertia[0], inertia[1]
            fv[0] += ev * u1 * u3
            fv[1] -= eu * u0 * u3
            fv[3] -= (ev - eu) * u0 * u1
        # sliding_mode_step
        s = [gc * x + dx for gc, x, dx in zip(f.c, e1, e2)]
        sw = f.switch(s)
        z = None
        if f.integrating:
            z = _ZEROS if self._integral is None or self._integral.shape != (4,) else self._integral.tolist()
        force = []
        u_out = []
        for (gc, mass, floor, limit, neg_eps, ki), si, swi, gain, e2i, xddi, fvi, zi in zip(
                f.axes, s, sw, k_list, e2, xdd, fv, _ZEROS if z is None else z):
            reaching = neg_eps * swi - gain * si
            if z is not None:
                reaching = reaching - ki * zi
            x = mass * ((xddi - fvi / mass) + reaching - gc * e2i)
            # np.minimum(np.maximum(x, floor), limit): NaN stays NaN, a tie gives the bound
            x = x if (x > floor or x != x) else floor
            x = x if (x < limit or x != x) else limit
            force.append(x)
            u_out.append(x / mass)
        k_out = k if isinstance(k, np.ndarray) and k.shape == (4,) else np.array(k_list)
        out = _make_output(np.array(e1), np.array(e2), np.array(s), k_out, np.array(u_out), np.array(force))
        if z is not None:
            # advance_integral
            znew = []
            isfinite = math.isfinite
            for (bound, neg_bound, floor, limit), fi, si, zi in zip(f.integral_axes, force, s, z):
                winding = (fi >= limit or fi <= floor) and _sign(fi) == -_sign(si)
                cand = zi if winding else zi + si * dt_s
                cand = cand if isfinite(cand) else 0.0
                cand = cand if cand > neg_bound else neg_bound  # np.maximum: a tie gives the
                znew.append(cand if cand < bound else bound)  # second argument (+-0 matter here)
            self._integral = np.array(znew)
        return out

    def _observed(
        self, state: AxisState, k: np.ndarray, e1: np.ndarray, e2: np.ndarray, xdd_d: np.ndarray, dt_s: float
    ) -> AxisOutput:
        """The law with the disturbance observer's estimate (and the integral, if any)."""
        assert self._observer is not None
        d_hat = self._observer.estimate(state.velocity)
        z = None
        if self.gains.integrating:
            z = self._integral
            if z is None or z.shape != e1.shape:
                z = np.zeros_like(e1)
        out = sliding_mode_step(self.model, self.gains, k, e1, e2, xdd_d, state.velocity, z, d_hat)
        if z is not None:
            self._integral = advance_integral(self.gains, self._bound, z, out, dt_s)
        self._observer.advance(state.velocity, out.force, dt_s)
        return out

    @property
    def disturbance(self) -> np.ndarray | None:
        """The observer's last estimate d_hat per axis (N, N m), None without one."""
        return None if self._observer is None else self._observer.last

    def reset(self) -> None:
        """Forget the integral and the observer (on arming): the next step starts from zero."""
        self._integral = None
        if self._observer is not None:
            self._observer.reset()


class DisturbanceObserver:
    """The first-order nominal-model observer of the module docstring, on (..., 4) arrays;
    axes with dob_bandwidth_rad_s 0 estimate 0."""

    def __init__(self, model: NominalModel, gains: SlidingGains) -> None:
        self.model = model
        self.bandwidth = gains.dob_bandwidth_rad_s
        self.on = gains.dob_bandwidth_rad_s > 0.0
        self.bound = np.where(self.on, gains.integral_limit, 0.0)
        self._q: np.ndarray | None = None
        self.last: np.ndarray | None = None

    def estimate(self, velocity: np.ndarray) -> np.ndarray:
        """d_hat at the measured velocity (N, N m), bounded; 0 at the first step."""
        lex = self.bandwidth * self.model.inertia * velocity
        if self._q is None or self._q.shape != lex.shape:
            self._q = -lex  # d_hat = 0: bumpless
        d_hat = np.where(self.on, self._q + lex, 0.0)
        d_hat = np.where(np.isfinite(d_hat), d_hat, 0.0)
        self.last = np.minimum(np.maximum(d_hat, -self.bound), self.bound)
        return self.last

    def advance(self, velocity: np.ndarray, force: np.ndarray, dt_s: float) -> None:
        """Step q over dt_s (s) with the force commanded at this step held."""
        assert self._q is not None
        lex = self.bandwidth * self.model.inertia * velocity
        a = np.exp(-self.bandwidth * dt_s)
        target = -(f_vis(self.model, velocity) + force + lex)
        q = a * self._q + (1.0 - a) * target
        # a q that would put d_hat beyond its bound is held at the bound (no wind-up)
        q = np.minimum(np.maximum(q, -self.bound - lex), self.bound - lex)
        self._q = np.where(np.isfinite(q), q, -lex)

    def reset(self) -> None:
        self._q = None
        self.last = None


_ZEROS = (0.0, 0.0, 0.0, 0.0)  # the integral before the first step
# positional constructor (drivers.positional): one a tick on the one-vehicle path
_make_output = positional_maker(AxisOutput)


def _one_vehicle(position: object) -> bool:
    """Whether ``position`` is one vehicle's: a (4,) float64 array, or 4 floats in a tuple
    (the loop's, straight from the estimate)."""
    if type(position) is tuple:
        return len(position) == 4
    return type(position) is np.ndarray and position.shape == (4,) and position.dtype == np.float64


def _floats(values: object) -> list[float] | tuple[float, ...]:
    """One vehicle's 4 values as Python floats: a float tuple as it is, an array's ``tolist``."""
    if type(values) is tuple:
        return values
    return np.asarray(values, dtype=float).tolist()


def _sign(x: float) -> float:
    """np.sign of one float (NaN stays NaN, so it equals nothing)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))  # np.sign(-0.0) is 0.0


class _LawFloats:
    """The law's constants as Python floats, for :meth:`_SlidingLaw._update_one`."""

    __slots__ = ("axes", "bound", "c", "coriolis", "floor", "gains", "inertia", "integral_axes", "integrating",
                 "ki", "limit", "lin", "model", "neg_bound", "neg_eps", "net", "quad", "switch")

    def __init__(self, model: NominalModel, gains: SlidingGains, bound: np.ndarray) -> None:
        self.model, self.gains = model, gains
        self.inertia = model.inertia.tolist()
        self.lin = model.linear_damping.tolist()
        self.quad = model.quadratic_damping.tolist()
        self.net = float(model.net_buoyancy_n)
        self.coriolis = bool(model.coriolis)
        self.c = gains.c.tolist()
        self.neg_eps = (-gains.eps).tolist()
        self.floor = gains.force_floor.tolist()
        self.limit = gains.force_limit.tolist()
        self.ki = gains.ki.tolist()
        self.integrating = gains.integrating
        self.bound = bound.tolist()
        self.neg_bound = (-bound).tolist()
        self.switch = _switch_floats(gains.switching)
        # per axis, what the law's loop and the integral's loop read together (one unpacking each)
        self.axes = tuple(zip(self.c, self.inertia, self.floor, self.limit, self.neg_eps, self.ki))
        self.integral_axes = tuple(zip(self.bound, self.neg_bound, self.floor, self.limit))


def _switch_floats(switching: AxisSwitching) -> Callable[[list[float]], list[float]]:
    """sw(s) of four floats: sat and sign in floats (the same bits); any tanh axis through
    the array function itself (numpy's tanh is not libm's)."""
    kinds, phi = switching.kinds, switching.phi.tolist()
    if len(kinds) != 4 or any(kind not in ("sat", "sign") for kind in kinds):
        return lambda s: switching(np.array(s)).tolist()
    axes = tuple(zip((kind == "sat" for kind in kinds), phi))  # (sat?, width) per axis

    def switch(s: list[float]) -> list[float]:
        out = []
        for x, (sat, width) in zip(s, axes):
            if sat:
                x = x / width
                x = -1.0 if x < -1.0 else x
                out.append(1.0 if x > 1.0 else x)
            else:
                out.append(_sign(x))
        return out

    return switch


class SlidingModeController(_SlidingLaw):
    """Conventional SMC with a fixed reaching-law gain (the paper's comparison)."""

    def __init__(self, model: NominalModel, gains: SlidingGains, gain: FixedGain) -> None:
        super().__init__(model, gains)
        self.gain = gain

    def _gain(self, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        return self.gain.k


class FuzzySlidingModeController(_SlidingLaw):
    """FSMC: the sliding-mode law with the reaching gain k set per step by the fuzzy adapter."""

    def __init__(self, model: NominalModel, gains: SlidingGains, gain: FuzzyGain) -> None:
        super().__init__(model, gains)
        self.gain = gain
        self._gain_lists: tuple[FuzzyGain, list[float], list[float], list[float], list[float]] | None = None

    def _gain(self, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        return self.gain.gain(e1, e2)

    def _gain_floats(self, e1: list[float], e2: list[float]) -> list[float] | np.ndarray:
        g = self.gain
        cache = self._gain_lists
        if cache is None or cache[0] is not g:
            cache = self._gain_lists = (g, g.k_min.tolist(), (g.k_max - g.k_min).tolist(), g.slope_e.tolist(),
                                        g.slope_de.tolist())
        _, k_min, k_span, se, sd = cache
        # FuzzyGain.gain_floats with its lists kept: normalise (clip to +-1), the adapter, k
        e, de = [], []
        for slope_e, slope_de, x, dx in zip(se, sd, e1, e2):
            x = slope_e * x
            x = -1.0 if x < -1.0 else x
            e.append(1.0 if x > 1.0 else x)
            x = slope_de * dx
            x = -1.0 if x < -1.0 else x
            de.append(1.0 if x > 1.0 else x)
        return [low + span * k for low, span, k in zip(k_min, k_span, adapt_saturated_floats(e, de))]

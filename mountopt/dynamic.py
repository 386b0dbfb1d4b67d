"""Frequency-dependent element stiffness: `k*(f) = k'(f) + i k''(f) = k'(f) (1 + i eta(f))`
per local axis, as CasADi expressions of the parameter vector and the frequency.

An element's stiffness along each local axis is one of, or a sum of:

- **constant** (the default): `k (1 + i eta)`, with the element's `stiffness` and `loss_factor`;
- **a table** of measured k'(f_n) and eta(f_n): interpolated by PCHIP (the monotone piecewise
  cubic Hermite interpolant of Fritsch and Carlson, as scipy's `PchipInterpolator`) in ln f. It
  has a continuous first derivative, so the NLP's derivatives exist everywhere, and it never
  overshoots the data: a rising stiffness stays rising, a positive loss factor positive, where a
  natural spline could swing below the points. Outside the table the end values hold. The
  element's `stiffness` scales the curve: `k'(f) = k T(f) / T(f_1)`. The curve is written in
  the truncated power basis (`truncated_powers`), with `max(z, 0) = (z + |z|) / 2`: no
  comparison or branch, so every exporter and `.nl` reader takes it;
- **a hydraulic fluid term** along one axis, added to the rubber part:
  `k_f (-w^2 m_e + i w c_e) / (k_f - w^2 m_e + i w c_e) + i w b_r`, whose real and imaginary
  parts are, with u = w^2 and `|D|^2 = (k_f - u m_e)^2 + u c_e^2`,
  `k_f u (u m_e^2 - m_e k_f + c_e^2) / |D|^2` and `k_f^2 w c_e / |D|^2 + w b_r`.

Every number (the table's knots and coefficients, the fluid's k_f, m_e, c_e, b_r) is an
entry of the parameter vector, so the expressions depend only on `ElementDynamics`: the
number of table points and the hydraulic axis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .problem import LOCAL_AXES, Mount

MIN_FREQUENCY_HZ = 1e-6  # ln f of a table is taken at no less than this (f = 0 is a static load)


@dataclass(frozen=True)
class ElementDynamics:
    """What fixes an element's frequency dependence symbolically: no numbers."""

    knots: int = 0  # points of its table; 0 for none
    hydraulic_axis: int | None = None  # 0, 1, 2 for u, v, w; None for no fluid

    @property
    def frequency_dependent(self) -> bool:
        return self.knots > 0 or self.hydraulic_axis is not None


def dynamics_of(mount: Mount) -> ElementDynamics:
    knots = len(mount.dynamic.frequencies_hz) if mount.dynamic is not None else 0
    axis = mount.hydraulic.axis if mount.hydraulic is not None else None
    return ElementDynamics(knots, axis)


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """dy/dx at the knots of the monotone piecewise cubic Hermite interpolant (Fritsch and
    Carlson's weighted harmonic mean of the neighbouring secants; zero at a local extremum;
    the shape-preserving three-point formula at the ends), as scipy's PchipInterpolator."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    h = np.diff(x)
    secant = np.diff(y) / h
    if len(x) == 2:
        return np.full(2, secant[0])
    slopes = np.zeros_like(y)
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    same_sign = secant[1:] * secant[:-1] > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / secant[:-1] + w2 / secant[1:])
    slopes[1:-1] = np.where(same_sign, harmonic, 0.0)
    slopes[0] = _end_slope(h[0], h[1], secant[0], secant[1])
    slopes[-1] = _end_slope(h[-1], h[-2], secant[-1], secant[-2])
    return slopes


def _end_slope(h0: float, h1: float, m0: float, m1: float) -> float:
    slope = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(slope) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(slope) > abs(3 * m0):
        return 3 * m0
    return float(slope)


def truncated_powers(x: np.ndarray, y: np.ndarray, slopes: np.ndarray) -> np.ndarray:
    """The piecewise cubic Hermite interpolant through (x, y) with `slopes`, in the truncated
    power basis: `p(x) = c0 + c1 s + c2 s^2 + c3 s^3 + sum_k a_k (x - x_k)_+^2 + b_k (x - x_k)_+^3`
    with s = x - x_0, over the interior knots x_k. Its value and slope are continuous, so the
    cubics of neighbouring intervals differ by a (x - x_k)^2 + b (x - x_k)^3 alone. Returns
    [c0, c1, c2, c3, a_1, b_1, a_2, b_2, ...]."""
    h = np.diff(x)
    secant = np.diff(y) / h
    c2 = (3 * secant - 2 * slopes[:-1] - slopes[1:]) / h
    c3 = (slopes[:-1] + slopes[1:] - 2 * secant) / h**2
    jumps = []
    for k in range(1, len(x) - 1):
        # the previous cubic's s^2 coefficient about x_k is c2 + 3 c3 h
        jumps += [c2[k] - (c2[k - 1] + 3 * c3[k - 1] * h[k - 1]), c3[k] - c3[k - 1]]
    return np.array([y[0], slopes[0], c2[0], c3[0], *jumps])


def _ramp(z):
    """max(z, 0) as (z + |z|) / 2: smooth enough squared or cubed, and every .nl reader has
    abs, where comparisons and if-then-else are missing from some."""
    return 0.5 * (z + ca.fabs(z))


def piecewise_cubic(x, knots: list, coefficients: list):
    """The interpolant of `truncated_powers` at x (SX, MX or a number), held at its end values
    outside the knots."""
    low, high = knots[0], knots[-1]
    x = high - _ramp(high - (low + _ramp(x - low)))  # clamped to [low, high]
    s = x - low
    total = coefficients[0] + s * (coefficients[1] + s * (coefficients[2] + s * coefficients[3]))
    for k, knot in enumerate(knots[1:-1]):
        r = _ramp(x - knot)
        total += r**2 * (coefficients[4 + 2 * k] + r * coefficients[5 + 2 * k])
    return total


TABLE_FIELDS = ("shape", "loss")


def table_parameters(mount: Mount) -> list[tuple[str, float]]:
    """The parameters of an element's table: the knots ln f_n, and per axis the truncated
    power coefficients of the PCHIP curves T(f) / T(f_1) and eta(f) in ln f."""
    table = mount.dynamic
    if table is None:
        return []
    prefix = f"mounts.{mount.name}.dynamic"
    knots = np.log(np.asarray(table.frequencies_hz, float))
    stiffness = np.asarray(table.stiffness, float)
    curves = {"shape": stiffness / stiffness[0], "loss": np.asarray(table.loss_factor, float)}
    values = [(f"{prefix}.log_frequency.{n}", float(v)) for n, v in enumerate(knots)]
    for field in TABLE_FIELDS:
        for a, axis in enumerate(LOCAL_AXES):
            column = curves[field][:, a]
            coefficients = truncated_powers(knots, column, pchip_slopes(knots, column))
            values += [
                (f"{prefix}.{field}.{axis}.{n}", float(c)) for n, c in enumerate(coefficients)
            ]
    return values


def table_size(knots: int) -> int:
    """Coefficients of one curve of a table of `knots` points."""
    return 4 + 2 * (knots - 2)


HYDRAULIC_FIELDS = ("k_f", "m_e", "c_e", "b_r")


def hydraulic_parameters(mount: Mount) -> list[tuple[str, float]]:
    fluid = mount.hydraulic
    if fluid is None:
        return []
    numbers = (fluid.fluid_stiffness, fluid.fluid_mass, fluid.track_damping, fluid.rubber_damping)
    return [
        (f"mounts.{mount.name}.hydraulic.{key}", float(value))
        for key, value in zip(HYDRAULIC_FIELDS, numbers, strict=True)
    ]


def fluid_stiffness(frequency_hz, k_f, m_e, c_e):
    """Real and imaginary parts of `k_f (-w^2 m_e + i w c_e) / (k_f - w^2 m_e + i w c_e)`."""
    omega = 2 * np.pi * frequency_hz
    u = omega**2
    denominator = (k_f - u * m_e) ** 2 + u * c_e**2
    real = k_f * u * (u * m_e**2 - m_e * k_f + c_e**2) / denominator
    imag = k_f**2 * omega * c_e / denominator
    return real, imag


Lookup = Callable[[str], object]


def local_complex_stiffness(
    lookup: Lookup, name: str, dynamics: ElementDynamics, frequency_hz
) -> tuple[list, list]:
    """k' and k'' along u, v, w of one element at `frequency_hz` (a symbol or a number).
    `lookup(parameter name)` gives the parameter's value or symbol."""
    prefix = f"mounts.{name}"
    stiffness = [lookup(f"{prefix}.stiffness.{axis}") for axis in LOCAL_AXES]
    loss = lookup(f"{prefix}.loss_factor")
    if dynamics.knots:
        x = ca.log(MIN_FREQUENCY_HZ + _ramp(frequency_hz - MIN_FREQUENCY_HZ))
        count = dynamics.knots
        knots = [lookup(f"{prefix}.dynamic.log_frequency.{n}") for n in range(count)]

        def curve(field: str, axis: str):
            coefficients = [
                lookup(f"{prefix}.dynamic.{field}.{axis}.{n}") for n in range(table_size(count))
            ]
            return piecewise_cubic(x, knots, coefficients)

        real, imag = [], []
        for k, axis in zip(stiffness, LOCAL_AXES, strict=True):
            storage = k * curve("shape", axis)
            real.append(storage)
            imag.append(storage * curve("loss", axis))
    else:
        real, imag = list(stiffness), [loss * k for k in stiffness]
    if dynamics.hydraulic_axis is not None:
        a = dynamics.hydraulic_axis
        k_f, m_e, c_e, b_r = (lookup(f"{prefix}.hydraulic.{key}") for key in HYDRAULIC_FIELDS)
        fluid_real, fluid_imag = fluid_stiffness(frequency_hz, k_f, m_e, c_e)
        real[a] = real[a] + fluid_real
        imag[a] = imag[a] + fluid_imag + 2 * np.pi * frequency_hz * b_r
    return real, imag

"""The statistical studies against deterministic quadrature of closed-form frequencies: the
Sobol indices of `sensitivity --method sobol`, and the pass rates, percentiles and corners of
`robustness` (uniform and normal tolerances).

The system: a 100 kg block on three axis-aligned mounts a, b, c, free in x, y, z alone (its
rotations held), so that its three modes are the translations, each on its own local axis
(u -> x, v -> y, w -> z), with `f = sqrt(K / m) / 2 pi` and `K` the sum of the mounts'
stiffness along that axis. Mount a sits on a bracket in series (`k ka / (k + ka)`), which
makes K nonlinear in a's stiffness and a's two stiffnesses interact: the total Sobol index of
each exceeds its first-order index by 0.046, so that the check tells the two apart.

None of the references below runs mountopt: they integrate the closed form (Gauss-Legendre
tensor grids, `scipy.integrate.quad` of the distributions, the exact CDF of a sum of
uniform or normal deviations), or enumerate it at the corners.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from builders import written
from conftest import run_cli
from numpy.polynomial.legendre import leggauss
from scipy import integrate, stats

from mountopt.schema import load_problem
from mountopt.studies.robustness import PERCENTILES, robustness
from mountopt.studies.sensitivity import sobol_sensitivity

MASS = 100.0  # kg
STIFFNESS = {"a": (40.0, 60.0, 150.0), "b": (40.0, 60.0, 100.0), "c": (40.0, 60.0, 100.0)}  # N/mm
ATTACHMENT = (2000.0, 2000.0, 180.0)  # N/mm, in series with mount a along u, v, w
TOLERANCE_PERCENT = {"a": (10.0, 5.0, 20.0), "b": (15.0, 10.0, 5.0), "c": (5.0, 20.0, 10.0)}
BAND = (5.4, 8.4)  # Hz: x (5.51 Hz nominal) near the lower edge, z (8.45 Hz) at the upper
AXES = {"x": 0, "y": 1, "z": 2}  # each translation's mount axis: u, v, w
PARTS = [f"{mount}.{axis}" for mount in "abc" for axis in "uvw"]  # the toleranced order

# Sobol: the design variables (path, lower, upper in N/mm), uniform over their bounds.
VARIABLES = (
    ("mounts.a.stiffness.w", 50.0, 250.0),
    ("mounts.a.attachment_stiffness.w", 60.0, 300.0),
    ("mounts.b.stiffness.w", 80.0, 120.0),
    ("mounts.a.stiffness.u", 20.0, 60.0),
    ("mounts.b.stiffness.u", 30.0, 50.0),
)
SOBOL_SAMPLES = 4096
# Over 40 scramble seeds, SALib's estimators at N = 4096 on these closed forms spread by a
# standard deviation of at most 5.9e-4 (`test_the_sobol_tolerance_is_six_times_the_spread`
# measures it again on 8); iid sampling would spread 0.014 at this N (1 / sqrt(N)). The
# tolerance is more than eight of those deviations, and a ninth of the least gap it must
# resolve (ST - S1 of a's stiffness and of its bracket, 0.046).
SOBOL_TOLERANCE = 5e-3

MONTE_CARLO_SAMPLES = 200_000
BINOMIAL_BOUND = 4.0  # standard errors of a proportion of MONTE_CARLO_SAMPLES draws


def _document(distribution: str) -> dict:
    def mount(name: str) -> dict:
        entry = {
            "name": name,
            "connects": ["block", "ground"],
            "position": {"a": [300, 200, 0], "b": [-300, 200, 0], "c": [0, -250, 0]}[name],
            "stiffness": list(STIFFNESS[name]),
        }
        if name == "a":
            entry["attachment_stiffness"] = list(ATTACHMENT)
        return entry

    return {
        "name": "block on three mounts",
        "bodies": {
            "block": {"mass": MASS, "cg": [0, 0, 0], "inertia": {"xx": 5, "yy": 6, "zz": 7}}
        },
        "mounts": [mount(name) for name in "abc"],
        "variants": {"translations": {"free": {"block": ["x", "y", "z"]}}},
        "optimization": {
            "variables": [{"path": p, "lower": lo, "upper": hi} for p, lo, hi in VARIABLES],
            "constraints": {"frequency_band_hz": list(BAND), "min_separation_hz": None},
        },
        "tolerances": {
            "stiffness_percent": {name: list(v) for name, v in TOLERANCE_PERCENT.items()},
            "distribution": distribution,
        },
    }


@pytest.fixture(scope="module")
def problem_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("quadrature")
    files = {d: written(folder / f"{d}.yaml", _document(d)) for d in ("uniform", "normal")}
    bare = _document("uniform")
    del bare["optimization"], bare["tolerances"]
    files["no_variables"] = written(folder / "no_variables.yaml", bare)
    return files


# --- the closed form -----------------------------------------------------------------------


def _series(k, attachment):
    return k * attachment / (k + attachment)


def _frequency(a, b, c, attachment):
    """Hz of the translation whose axis has these stiffnesses (N/mm), a in series."""
    return np.sqrt((_series(a, attachment) + b + c) * 1e3 / MASS) / (2 * np.pi)


def _stiffness_of(frequency_hz: float) -> float:
    """The K (N/mm) of an axis at this frequency."""
    return MASS * (2 * np.pi * frequency_hz) ** 2 / 1e3


def _axis_frequencies(factors: dict[str, float]) -> dict[str, float]:
    """The three frequencies with each stiffness `PART` scaled by factors[PART]."""
    result = {}
    for direction, axis in AXES.items():
        a, b, c = (STIFFNESS[m][axis] * factors[f"{m}.{'uvw'[axis]}"] for m in "abc")
        result[direction] = float(_frequency(a, b, c, ATTACHMENT[axis]))
    return result


def _band_margin(frequencies) -> float:
    return min(min(f - BAND[0], BAND[1] - f) for f in frequencies)


# --- 1. Sobol indices ----------------------------------------------------------------------


def _sobol_reference(response, lower, upper, nodes: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """S_i = Var(E[f | x_i]) / Var(f) and S_Ti = E[Var(f | x_~i)] / Var(f) for x uniform on
    the box, by a Gauss-Legendre tensor grid of `nodes` per dimension."""
    points, weights = leggauss(nodes)
    points, weights = (points + 1) / 2, weights / 2  # on [0, 1]
    d = len(lower)
    grid = np.meshgrid(
        *[lo + (hi - lo) * points for lo, hi in zip(lower, upper, strict=True)], indexing="ij"
    )
    f = response(*grid)
    w = np.ones([nodes] * d)
    for i in range(d):
        w = w * weights.reshape([nodes if j == i else 1 for j in range(d)])
    mean = np.sum(w * f)
    variance = np.sum(w * (f - mean) ** 2)
    first, total = [], []
    for i in range(d):
        others = tuple(j for j in range(d) if j != i)
        conditional = np.sum(w * f, axis=others) / weights  # E[f | x_i] at each node
        first.append(np.sum(weights * (conditional - mean) ** 2) / variance)
        rest = np.sum(w, axis=i)  # the weights of x_~i
        mean_i = np.sum(w * f, axis=i) / rest
        variance_i = np.sum(w * f**2, axis=i) / rest - mean_i**2  # Var(f | x_~i)
        total.append(np.sum(rest * variance_i) / variance)
    return np.array(first), np.array(total)


@dataclass(frozen=True)
class SobolCase:
    """One frequency of one Sobol study: it depends on the variables `columns` alone."""

    variables: str  # "file": the file's design variables; "default": +-30 % of each stiffness
    key: str
    axis: int
    columns: tuple[int, ...]  # its variables, in the order `response` takes them

    @property
    def box(self) -> tuple[list[float], list[float]]:
        bounds = FILE_BOUNDS if self.variables == "file" else DEFAULT_BOUNDS
        return [bounds[j][0] for j in self.columns], [bounds[j][1] for j in self.columns]

    @property
    def size(self) -> int:
        return len(FILE_BOUNDS if self.variables == "file" else DEFAULT_BOUNDS)

    def response(self, *values):
        """The frequency at these values of its variables (N/mm)."""
        fixed = {m: STIFFNESS[m][self.axis] for m in "abc"}
        if self.variables == "file" and self.axis == 2:  # a.w, a's bracket along w, b.w
            a, attachment, b = values
            return _frequency(a, b, fixed["c"], attachment)
        if self.variables == "file":  # a.u, b.u
            return _frequency(*values, fixed["c"], ATTACHMENT[self.axis])
        return _frequency(*values, ATTACHMENT[self.axis])  # a, b, c along the axis


FILE_BOUNDS = [(lower, upper) for _, lower, upper in VARIABLES]
DEFAULT_BOUNDS = [(0.7 * STIFFNESS[m][i], 1.3 * STIFFNESS[m][i]) for m in "abc" for i in range(3)]
SOBOL_CASES = (
    SobolCase("file", "frequency_z", 2, (0, 1, 2)),
    SobolCase("file", "frequency_x", 0, (3, 4)),
    *(SobolCase("default", f"frequency_{d}", i, (i, 3 + i, 6 + i)) for d, i in AXES.items()),
)


@pytest.mark.parametrize("case", SOBOL_CASES, ids=lambda c: f"{c.variables}-{c.key}")
def test_the_quadrature_has_converged(case):
    coarse = _sobol_reference(case.response, *case.box, nodes=12)
    fine = _sobol_reference(case.response, *case.box, nodes=24)
    np.testing.assert_allclose(coarse, fine, atol=1e-10)


@functools.cache
def _salib_sample(size: int, seed: int) -> np.ndarray:
    from SALib.sample import sobol as sample

    definition = {
        "num_vars": size,
        "names": [f"x{j}" for j in range(size)],
        "bounds": [[0, 1]] * size,
    }
    return sample.sample(definition, SOBOL_SAMPLES, calc_second_order=False, seed=seed)


def test_the_sobol_tolerance_is_six_times_the_spread():
    """SALib's scrambled Sobol' estimators at N = SOBOL_SAMPLES on the closed forms
    themselves (with the studies' count of variables), over 8 seeds: the spread that
    SOBOL_TOLERANCE must cover, measured, not assumed."""
    from SALib.analyze import sobol as analyze

    for case in SOBOL_CASES:
        lower, upper = (np.array(v) for v in case.box)
        names = [f"x{j}" for j in range(case.size)]
        definition = {"num_vars": case.size, "names": names, "bounds": [[0, 1]] * case.size}
        chosen = [*case.columns, *(case.size + j for j in case.columns)]  # its S1, then ST
        estimates = []
        for seed in range(8):
            unit = _salib_sample(case.size, seed)[:, list(case.columns)]
            y = case.response(*(lower + unit * (upper - lower)).T)
            found = analyze.analyze(
                definition, y, calc_second_order=False, num_resamples=2, seed=seed + 1
            )
            estimates.append(np.r_[found["S1"], found["ST"]][chosen])
        assert 6 * np.std(estimates, axis=0).max() < SOBOL_TOLERANCE, case


@pytest.fixture(scope="module")
def sobol(problem_files):
    """The study of the file's design variables, and of the default box (no variables)."""
    return {
        name: sobol_sensitivity(load_problem(problem_files[name]), samples=SOBOL_SAMPLES)
        for name in ("uniform", "no_variables")
    }


def test_sobol_indices_match_the_quadrature(sobol):
    """With the file's variables: z depends on a's stiffness (span 200 N/mm) and its bracket
    (240) in series, and on b's (40); x on a's (40) and b's (20) u stiffness; y on none.
    With none, each frequency depends on the three mounts' stiffness along its axis, +-30 %
    (a's in series with its bracket)."""
    file, default = sobol["uniform"], sobol["no_variables"]
    assert file.variables == tuple(path for path, _, _ in VARIABLES)
    assert default.variables == tuple(
        f"mounts.{part.replace('.', '.stiffness.')}" for part in PARTS
    )
    for result in (file, default):
        assert result.samples == SOBOL_SAMPLES * (len(result.variables) + 2)
    for case in SOBOL_CASES:
        result = file if case.variables == "file" else default
        first, total = _sobol_reference(case.response, *case.box)
        columns = list(case.columns)
        np.testing.assert_allclose(
            result.first_order[case.key][columns], first, atol=SOBOL_TOLERANCE
        )
        np.testing.assert_allclose(result.total[case.key][columns], total, atol=SOBOL_TOLERANCE)
        ignored = [j for j in range(len(result.variables)) if j not in columns]
        assert np.abs(result.first_order[case.key][ignored]).max() < 1e-9
        assert np.abs(result.total[case.key][ignored]).max() < 1e-9
    for key in ("frequency_y", "decoupling_x", "decoupling_y", "decoupling_z"):
        assert not np.any(file.first_order[key]) and not np.any(file.total[key])


# --- 2. the Monte Carlo pass rate, and 3. percentiles and corners --------------------------


def _uniform_sum_cdf(x: float, half_widths) -> float:
    """P(sum_i d_i <= x), d_i uniform on [-h_i, h_i] independent: the exact piecewise
    polynomial (inclusion-exclusion over the upper ends of the shifted d_i + h_i)."""
    widths = 2 * np.asarray(half_widths, float)
    shifted = x + 0.5 * widths.sum()
    n = len(widths)
    terms = (
        (-1) ** sum(chosen) * max(shifted - float(np.dot(chosen, widths)), 0.0) ** n
        for chosen in itertools.product((0, 1), repeat=n)
    )
    return sum(terms) / (math.factorial(n) * float(np.prod(widths)))


def _axis_probability(axis: int, distribution: str, low: float, high: float) -> float:
    """P(low <= K <= high) for K of this axis (N/mm) as built: a quadrature over mount a's
    deviation (in series: nonlinear), the exact CDF of b's and c's (linear) inside."""
    k = {m: STIFFNESS[m][axis] for m in "abc"}
    t = {m: TOLERANCE_PERCENT[m][axis] / 100 for m in "abc"}
    spread = [k["b"] * t["b"], k["c"] * t["c"]]  # of b + c per unit deviation
    if distribution == "uniform":
        density, span = (lambda u: 0.5), (-1.0, 1.0)

        def inner(x):
            return _uniform_sum_cdf(x, spread)
    else:
        sigma = 1 / 3
        density, span = stats.norm(0, sigma).pdf, (-8 * sigma, 8 * sigma)

        def inner(x):
            return stats.norm.cdf(x / (sigma * math.hypot(*spread)))

    def integrand(u):
        rest = _series(k["a"] * (1 + t["a"] * u), ATTACHMENT[axis]) + k["b"] + k["c"]
        upper = inner(high - rest) if math.isfinite(high) else 1.0
        return density(u) * (upper - inner(low - rest))

    value, error = integrate.quad(integrand, *span, limit=200, epsabs=1e-12, epsrel=1e-10)
    assert error < 1e-8
    return value


def _band_probability(distribution: str) -> float:
    """Every mode in the band: a product, the three axes' stiffnesses being independent."""
    low, high = (_stiffness_of(f) for f in BAND)
    return math.prod(_axis_probability(a, distribution, low, high) for a in AXES.values())


def _binomial_bound(p: float, n: int) -> float:
    return BINOMIAL_BOUND * math.sqrt(p * (1 - p) / n)


def test_the_uniform_sum_cdf_against_a_quadrature_of_its_density():
    """The exact CDF used above against scipy's integral over the first deviation of the
    share of the second below x - u (its kinks given to quad)."""
    h = (3.0, 1.2)
    for x in (-4.0, -2.0, -0.3, 0.0, 1.9, 3.5, 5.0):
        share, _ = integrate.quad(
            lambda u, x=x: np.clip((x - u + h[1]) / (2 * h[1]), 0.0, 1.0) / (2 * h[0]),
            -h[0], h[0], points=[x - h[1], x + h[1]], epsabs=1e-13,
        )  # fmt: skip
        assert _uniform_sum_cdf(x, h) == pytest.approx(share, abs=1e-10)
    assert _uniform_sum_cdf(-9.0, h) == 0.0 and _uniform_sum_cdf(9.0, h) == pytest.approx(1.0)


@pytest.fixture(scope="module")
def uniform_study(problem_files, tmp_path_factory):
    """`mountopt robustness` as a user runs it, with the corners, read from its JSON."""
    out = tmp_path_factory.mktemp("robustness")
    done = run_cli(
        "robustness", problem_files["uniform"], "--samples", MONTE_CARLO_SAMPLES, "--seed", 1,
        "--corners", "--json", "--out", out, cwd=out,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_uniform_pass_rate_matches_the_quadrature(uniform_study):
    expected = _band_probability("uniform")
    assert 0.1 < expected < 0.9  # the band cuts through the spread of x and of z
    assert uniform_study["samples"] == MONTE_CARLO_SAMPLES
    assert [p.removeprefix("mounts.").replace(".stiffness", "") for p in
            uniform_study["tolerances"]["parameters"]] == PARTS  # fmt: skip
    rate = uniform_study["criteria"]["frequency_band_hz"]
    assert rate == uniform_study["pass_rate"]
    assert rate == pytest.approx(expected, abs=_binomial_bound(expected, MONTE_CARLO_SAMPLES))


@pytest.fixture(scope="module")
def normal_study(problem_files):
    """The same Monte Carlo through the Python API, the tolerances normal (3 sigma)."""
    return robustness(load_problem(problem_files["normal"]), samples=MONTE_CARLO_SAMPLES, seed=2)


def test_the_normal_pass_rate_matches_the_quadrature(normal_study):
    """The rate, and each mode's share of samples in the band (which a rate alone could meet
    by errors that cancel between x and z)."""
    expected = _band_probability("normal")
    assert 0.1 < expected < 0.9
    rate = normal_study.monte_carlo.pass_rate
    assert rate == pytest.approx(expected, abs=_binomial_bound(expected, MONTE_CARLO_SAMPLES))
    low, high = (_stiffness_of(f) for f in BAND)
    for j, direction in enumerate(normal_study.directions):
        frequencies = normal_study.frequencies_hz[:, j]
        share = np.mean((frequencies >= BAND[0]) & (frequencies <= BAND[1]))
        p = _axis_probability(AXES[direction], "normal", low, high)
        assert share == pytest.approx(p, abs=max(_binomial_bound(p, MONTE_CARLO_SAMPLES), 1e-12))


def _percentiles(study) -> list[tuple[str, dict[int, float]]]:
    """(direction, {percentile: Hz}) of each mode, from the JSON or from the API's result."""
    if isinstance(study, dict):
        return [
            (m["direction"], {int(k[1:]): v for k, v in m["frequency_hz"].items()})
            for m in study["modes"]
        ]
    return [(m.direction, dict(zip(PERCENTILES, m.frequency_hz, strict=True))) for m in study.modes]


@pytest.mark.parametrize("distribution", ["uniform", "normal"])
def test_the_percentiles_of_each_mode_match_its_distribution(distribution, request):
    """The reported p-th percentile q of each mode's frequency: F(q) of the quadrature is p
    within the binomial bound of the sample (the share of samples below q is p)."""
    study = request.getfixturevalue(f"{distribution}_study")
    modes = _percentiles(study)
    assert [d for d, _ in modes] == list(AXES)
    for direction, percentiles in modes:
        assert list(percentiles) == list(PERCENTILES)
        for percent, value in percentiles.items():
            p = percent / 100
            below = _axis_probability(
                AXES[direction], distribution, -math.inf, _stiffness_of(value)
            )
            assert below == pytest.approx(p, abs=_binomial_bound(p, MONTE_CARLO_SAMPLES))


def test_the_corners_and_their_worst_match_the_closed_form(uniform_study):
    """All 2^9 corners of the box, enumerated with the closed form: the share in the band and
    the least margin; the reported worst corner and worst sample have the margins that the
    closed form gives at their stiffness factors."""
    corners = uniform_study["corners"]
    assert corners["count"] == corners["total"] == 2 ** len(PARTS)
    margins = []
    for signs in itertools.product((-1.0, 1.0), repeat=len(PARTS)):
        factors = {
            part: 1 + s * TOLERANCE_PERCENT[part[0]]["uvw".index(part[2])] / 100
            for part, s in zip(PARTS, signs, strict=True)
        }
        margins.append(_band_margin(_axis_frequencies(factors).values()))
    margins = np.array(margins)
    assert 0 < corners["pass_rate"] < 1
    assert corners["pass_rate"] == pytest.approx(np.mean(margins >= 0), abs=1e-12)
    worst = corners["worst"]
    assert worst["margin"] == pytest.approx(margins.min(), rel=1e-9)
    # corner k sets u_i = +1 where bit i of k is (the first parameter the highest bit): the
    # order of itertools.product above
    assert margins[worst["sample"]["index"]] == pytest.approx(margins.min(), rel=1e-9)
    for study in (worst, uniform_study["worst"]):
        at = _axis_frequencies(study["sample"]["stiffness_factor"])
        assert study["margin"] == pytest.approx(_band_margin(at.values()), rel=1e-9)
    assert uniform_study["worst"]["margin"] >= margins.min()

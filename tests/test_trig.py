"""cos_sin against libm (glibc's cos and sin, correctly rounded in nearly every case).

Error is measured in ulps of libm's result: |ours - libm| / spacing(|libm|). fdlibm's
polynomials are within one ulp of the true value and so is libm, so the bound a correct
port must meet is 1 ulp of libm's result (2 would allow both to err the two ways; the
port meets 1 on every angle tried, and most angles agree bit for bit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from wmr_adrc.robot.trig import COS_SIN_MAX, cos_sin


@njit(cache=False)
def _ulps(xs):
    worst = 0.0
    differ = 0
    for x in xs:
        c, s = cos_sin(x)
        ec = abs(c - np.cos(x)) / np.spacing(abs(np.cos(x)))
        es = abs(s - np.sin(x)) / np.spacing(abs(np.sin(x)))
        worst = max(worst, ec, es)
        differ += (ec != 0.0) + (es != 0.0)
    return worst, differ / (2 * len(xs))


@pytest.mark.parametrize("scale", [math.pi / 4, 4.0, 40.0, 5e3, 0.99 * COS_SIN_MAX])
def test_within_one_ulp_of_libm_and_mostly_equal(scale):
    xs = np.random.default_rng(7).uniform(-scale, scale, 400_000)
    worst, differ = _ulps(xs)
    assert worst <= 1.0
    assert differ < 0.08  # measured 3-4 %: a wrong coefficient or quadrant would differ everywhere


def test_near_multiples_of_half_pi():
    """Where the reduction cancels most bits: x next to k pi/2, every k up to 1e5 rad.

    There the argument loses up to ~70 bits, so the second and third rounds of the
    reduction (pi/2 to 118 and 151 bits) decide the result: with them it matches glibc's
    bit for bit on all but 2 of these 509,000 values (measured; without the third round 18
    differ, without the second the error is ~4e9 ulps).
    """
    k = np.arange(-63_662, 63_663)
    base = (math.pi / 2) * k
    up = np.nextafter(base, np.inf)
    xs = np.concatenate([base, up, np.nextafter(base, -np.inf), np.nextafter(up, np.inf)])
    xs = xs[np.abs(xs) < COS_SIN_MAX]
    worst, differ = _ulps(xs)
    assert worst <= 1.0
    assert differ * 2 * len(xs) <= 5


def test_beyond_the_reduction_range_is_libm():
    xs = np.exp(np.random.default_rng(5).uniform(math.log(COS_SIN_MAX), math.log(1e15), 300))
    for x in np.concatenate([xs, -xs, [COS_SIN_MAX, -COS_SIN_MAX]]):
        assert cos_sin(x) == (math.cos(x), math.sin(x))


def test_it_is_the_inlined_port_not_libm():
    """The module's claim: its own polynomials (within 1 ulp, not always glibc's last bit)."""
    _, differ = _ulps(np.random.default_rng(11).uniform(-3.0, 3.0, 100_000))
    assert differ > 0.01


@pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63, reason="needs an 80-bit or wider long double")
def test_rounding_against_long_double():
    """Error against the long-double sin/cos (64-bit mantissa: the truth to ~1e-19), in ulps.

    fdlibm's kernels with the reduction's tail round within 0.77 ulp here, and above half
    an ulp in 2.8 % of angles (measured on these points; glibc: 0.51 and 0.1 %). Dropping
    the tail's 0.5 z y term, or its sign, gives 0.90-0.96 ulp and 4.2-4.5 %.
    """
    rng = np.random.default_rng(1)
    xs = np.concatenate(
        [rng.uniform(-40, 40, 300_000), (math.pi / 2) * np.arange(1, 30_000) + rng.uniform(-1e-3, 1e-3, 29_999)]
    )
    c, s = _many(xs)
    worst = 0.0
    above = 0
    for got, want in ((c, np.cos(xs.astype(np.longdouble))), (s, np.sin(xs.astype(np.longdouble)))):
        err = np.abs((got.astype(np.longdouble) - want) / np.spacing(np.abs(got))).astype(float)
        worst = max(worst, float(err.max()))
        above += int(np.sum(err > 0.5))
    assert worst <= 0.85
    assert above / (2 * len(xs)) < 0.035


@njit(cache=False)
def _many(xs):
    c = np.empty_like(xs)
    s = np.empty_like(xs)
    for i in range(len(xs)):
        c[i], s[i] = cos_sin(xs[i])
    return c, s


def test_symmetry_zero_tiny_and_non_finite():
    xs = np.random.default_rng(3).uniform(-50.0, 50.0, 2000)
    for x in xs:
        c, s = cos_sin(x)
        cm, sm = cos_sin(-x)
        assert cm == c and sm == -s  # even and odd exactly
        assert abs(c * c + s * s - 1.0) <= 4e-16
    assert cos_sin(0.0) == (1.0, 0.0)
    c, s = cos_sin(-0.0)
    assert c == 1.0 and math.copysign(1.0, s) == -1.0  # sin(-0) = -0
    assert cos_sin(1e-300) == (1.0, 1e-300)
    assert cos_sin(3e-9) == (math.cos(3e-9), math.sin(3e-9))
    for bad in (math.inf, -math.inf, math.nan):
        assert all(math.isnan(v) for v in cos_sin(bad))
    big = 3.0 * COS_SIN_MAX  # beyond the reduction's range: libm itself
    assert cos_sin(big) == (math.cos(big), math.sin(big))


def test_quadrants():
    """The four quadrants' sign and swap: cos_sin(x + k pi/2) rotates (c, s) by k quarter turns."""
    for x in (0.3, 1.0, -0.7):
        c, s = cos_sin(x)
        for k, (ce, se) in enumerate([(c, s), (-s, c), (-c, -s), (s, -c)]):
            ck, sk = cos_sin(x + k * math.pi / 2)
            assert ck == pytest.approx(ce, abs=1e-15) and sk == pytest.approx(se, abs=1e-15)

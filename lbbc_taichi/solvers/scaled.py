"""Scaled arithmetic: a non-negative number as a float mantissa and an integer exponent.

``x = m 2^e`` never underflows, whatever the magnitude: the log field's values fall
below 1e-4000 in a maze.  Sums of non-negative terms are exact to the rounding of a
plain sum (each term is rescaled by a power of two, which is exact); nothing here
runs exp or log.  A zero has mantissa 0 and exponent :data:`ZERO_EXPONENT`.
"""

import numpy as np
import taichi as ti

#: The exponent of a zero: far below any other, so a zero never sets a reference.
ZERO_EXPONENT = -(1 << 28)


@ti.func
def power_of_two(k, f64: ti.template()):
    """``2^k`` for an integer ``k`` (zero below the smallest normal number, the largest power
    above the largest), built from its bits without a branch."""
    out = 0.0
    if ti.static(f64):
        out = ti.bit_cast(ti.cast(ti.min(ti.max(k, -1023), 1023) + 1023, ti.u64) << 52, ti.f64)
    else:
        out = ti.bit_cast(ti.cast(ti.min(ti.max(k, -127), 127) + 127, ti.u32) << 23, ti.f32)
    return out


@ti.func
def split_float(x, f64: ti.template()):
    """``(mantissa in [1, 2), exponent)`` of a normal positive float, by masking its bits."""
    e = 0
    out = x
    if ti.static(f64):
        bits = ti.bit_cast(x, ti.u64)
        e = ti.cast((bits >> 52) & 0x7FF, ti.i32) - 1023
        out = ti.bit_cast((bits & ti.u64(0x800FFFFFFFFFFFFF)) | ti.u64(0x3FF0000000000000), ti.f64)
    else:
        bits = ti.bit_cast(x, ti.u32)
        e = ti.cast((bits >> 23) & 0xFF, ti.i32) - 127
        out = ti.bit_cast((bits & ti.u32(0x807FFFFF)) | ti.u32(0x3F800000), ti.f32)
    return out, e


@ti.func
def normalised(m, e, f64: ti.template()):
    """``(m, e)`` with the mantissa in [1, 2), or the zero ``(0, ZERO_EXPONENT)``."""
    out_m, out_e = 0.0, ti.static(ZERO_EXPONENT)
    if m > 0.0:
        out_m, shift = split_float(m, f64)
        out_e = e + shift
    return out_m, out_e


@ti.func
def add(am, ae, tm, te, f64: ti.template()):
    """``am 2^ae + tm 2^te`` (both non-negative) at the larger exponent."""
    out_m, out_e = am, ae
    if tm > 0.0:
        if te > ae:
            out_m, out_e = am * power_of_two(ae - te, f64) + tm, te
        else:
            out_m = am + tm * power_of_two(te - ae, f64)
    return out_m, out_e


def from_float(x):
    """``(mantissas, exponents)`` of non-negative floats (exact)."""
    frac, e = np.frexp(np.asarray(x, dtype=np.float64))
    return 2.0 * frac, np.where(frac > 0, e - 1, ZERO_EXPONENT).astype(np.int32)


def from_log(log_x):
    """``(mantissas in [1, 2), exponents)`` of the numbers whose logs are ``log_x``, made
    without forming them (they may lie far below float64's range); a zero where ``log_x``
    is not finite (``-inf``) or below the range of the exponents."""
    v = np.asarray(log_x, dtype=np.float64)
    ok = np.isfinite(v)
    with np.errstate(over="ignore", invalid="ignore"):
        e = np.floor(np.where(ok, v, 0.0) / np.log(2.0))
        frac, k = np.frexp(np.exp(np.where(ok, v, 0.0) - e * np.log(2.0)))
    e = e + k - 1                                  # the rounding may leave 2: renormalised
    zero = ~ok | (e <= ZERO_EXPONENT)
    return (np.where(zero, 0.0, 2.0 * frac),
            np.where(zero, ZERO_EXPONENT, e).astype(np.int32))


def to_log(mant, exps):
    """``log x`` of scaled numbers (``-inf`` for zeros)."""
    with np.errstate(divide="ignore"):
        return np.log(mant) + exps.astype(np.float64) * np.log(2.0)

"""Derivation of every constant of the single-precision math functions
(impgen/codegen/mathf.py): minimax polynomials by the Remez exchange in mpmath, the
splits of pi/2, ln 2 and pi/4 for exact Cody-Waite reduction, and the bits of 2/pi for the
large-argument reduction. Everything is exact or mpmath arithmetic at ``BITS`` bits, so
the constants are the same on every machine. ``python tests/support/mathf_fit.py`` prints them."""

import mpmath

__all__ = ["BITS", "f32", "minimax", "split", "derive"]

BITS = 128
_CTX = mpmath.MPContext()
_CTX.prec = BITS


def f32(x):
    """The float32 nearest the real ``x`` (ties to even), as a Python float (exact)."""
    with _CTX.workprec(24):
        return float(+_CTX.mpf(x))


def minimax(basis, target, a, b, grid=1500, iters=40):
    """Coefficients c minimising max |sum c_j basis_j(x) - target(x)| over [a, b] (Remez
    exchange on a Chebyshev grid of ``grid`` points), and that maximum."""
    ctx = _CTX
    n = len(basis)
    xs = [(a + b) / 2 - (b - a) / 2 * ctx.cos(ctx.pi * i / (grid - 1)) for i in range(grid)]
    phi = [[f(x) for f in basis] for x in xs]
    g = [target(x) for x in xs]
    ref = [round(i * (grid - 1) / (n)) for i in range(n + 1)]
    best = None
    for _ in range(iters):
        rows = [phi[k] + [(-1) ** i] for i, k in enumerate(ref)]
        sol = ctx.lu_solve(ctx.matrix(rows), ctx.matrix([g[k] for k in ref]))
        c = [sol[j] for j in range(n)]
        err = [ctx.fsum(cj * p for cj, p in zip(c, phi[k])) - g[k] for k in range(grid)]
        peak = max(abs(e) for e in err)
        best = (c, peak)
        ext = [k for k in range(grid) if (k == 0 or abs(err[k]) >= abs(err[k - 1]))
               and (k == grid - 1 or abs(err[k]) >= abs(err[k + 1]))]
        alt = []
        for k in ext:
            if alt and (err[k] > 0) == (err[alt[-1]] > 0):
                if abs(err[k]) > abs(err[alt[-1]]):
                    alt[-1] = k
            else:
                alt.append(k)
        while len(alt) > n + 1:
            alt.pop(0 if abs(err[alt[0]]) < abs(err[alt[-1]]) else -1)
        if len(alt) < n + 1 or alt == ref:
            break
        ref = alt
    return best


def split(value, bits):
    """``value`` as a sum of floats whose significands have ``bits[i]`` bits each (the
    last one 24): value ≈ sum, every part the nearest to what the previous left."""
    parts, rest = [], _CTX.mpf(value)
    for nb in bits:
        with _CTX.workprec(nb):
            p = float(+rest)
        parts.append(p)
        rest -= p
    return parts


def _odd_rel(f, n, b, first=1):
    """Minimax c for f(x) ~ x + sum_j c_j x^(2j+1), j = first.., relative error, [0, b]."""
    ctx = _CTX
    basis = [lambda x, j=j: x ** (2 * j + 1) / f(x) for j in range(first, first + n)]
    return minimax(basis, lambda x: 1 - x / f(x), b * ctx.mpf(2) ** -20, b)


def _words(n):
    """The first 32*n bits of 2/pi as n 32-bit words, most significant first."""
    with _CTX.workprec(32 * n + 64):
        bits = int(_CTX.floor(2 / _CTX.pi * _CTX.mpf(2) ** (32 * n)))
    return tuple(float((bits >> (32 * (n - 1 - j))) & 0xFFFFFFFF) for j in range(n))


def derive(sc_fast=8192.0, sc_parts=5):
    """{name: tuple of floats}: every constant of templates/mathf.c (float32 values). The
    fast sin/cos reduction covers |x| <= sc_fast with pi/2 in sc_parts parts, all but the
    last short enough that k*part is exact for every k = round(x*2/pi) there."""
    ctx = _CTX
    k_bits = int(ctx.nint(sc_fast * 2 / ctx.pi)).bit_length()
    sc_bits = (24 - k_bits,) * (sc_parts - 1) + (24,)
    tan_pi8 = ctx.tan(ctx.pi / 8) * (1 + ctx.mpf(2) ** -16)  # a little past the region edge
    tanh_small = ctx.atanh(ctx.mpf(1) / 2)
    half_ln2 = ctx.ln2 / 2 * (1 + ctx.mpf(2) ** -16)
    s_max = (ctx.sqrt(2) - 1) / (ctx.sqrt(2) + 1) * (1 + ctx.mpf(2) ** -16)
    cos_basis = [lambda r, j=j: r ** (2 * j) / ctx.cos(r) for j in range(2, 5)]
    exp_basis = [lambda r, j=j: r ** j / ctx.exp(r) for j in range(2, 7)]
    log_basis = [lambda s, j=j: s ** (2 * j + 1) / (2 * ctx.atanh(s)) for j in range(1, 4)]
    pi4 = ctx.pi / 4 * (1 + ctx.mpf(2) ** -16)
    fits = {
        "SIN": _odd_rel(ctx.sin, 3, pi4)[0],
        "COS": minimax(cos_basis, lambda r: (ctx.cos(r) - 1 + r * r / 2) / ctx.cos(r),
                       pi4 * ctx.mpf(2) ** -20, pi4)[0],
        "ATAN": _odd_rel(ctx.atan, 5, tan_pi8)[0],
        "TANH": _odd_rel(ctx.tanh, 5, tanh_small)[0],
        "EXP": minimax(exp_basis, lambda r: (ctx.exp(r) - 1 - r) / ctx.exp(r),
                       -half_ln2, half_ln2)[0],
        "LOG": minimax(log_basis, lambda s: 1 - s / ctx.atanh(s),
                       s_max * ctx.mpf(2) ** -20, s_max)[0],
    }
    out = {name: tuple(f32(c) for c in coeffs) for name, coeffs in fits.items()}
    two_over_pi = 2 / ctx.pi
    out.update(
        PIO2=tuple(split(ctx.pi / 2, sc_bits)),
        SC_FAST=(sc_fast,),
        TWO_OVER_PI_F=(f32(two_over_pi),),
        TWO_OVER_PI=_words(7),
        PIO2_Q31=(float(int(ctx.nint(ctx.pi / 2 * 2 ** 31))),),
        TAN_PI8=(f32(ctx.tan(ctx.pi / 8)),),
        TAN_3PI8=(f32(ctx.tan(3 * ctx.pi / 8)),),
        PIO4=tuple(split(ctx.pi / 4, (22, 24))),
        LOG2E=(f32(1 / ctx.ln2),),
        LN2=tuple(split(ctx.ln2, (16, 24))),
        TANH_SMALL=(f32(tanh_small),),
    )
    return out


if __name__ == "__main__":
    for name, values in derive().items():
        print(f"{name} = {values!r}")

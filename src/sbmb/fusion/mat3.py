"""3x3 matrices as row-major 9-tuples, written out for speed (MicroPython-safe)."""


def mul(a, b):
    """a b."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
            a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
            a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8)


def mul_transposed(a, b):
    """a b^T."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (a0 * b0 + a1 * b1 + a2 * b2, a0 * b3 + a1 * b4 + a2 * b5, a0 * b6 + a1 * b7 + a2 * b8,
            a3 * b0 + a4 * b1 + a5 * b2, a3 * b3 + a4 * b4 + a5 * b5, a3 * b6 + a4 * b7 + a5 * b8,
            a6 * b0 + a7 * b1 + a8 * b2, a6 * b3 + a7 * b4 + a8 * b5, a6 * b6 + a7 * b7 + a8 * b8)


def scaled(a, k):
    """k a."""
    return tuple([k * v for v in a])


def minus_outer(m, u, v, k):
    """m - k u v^T for 3-vectors u, v."""
    u0, u1, u2 = k * u[0], k * u[1], k * u[2]
    v0, v1, v2 = v
    return (m[0] - u0 * v0, m[1] - u0 * v1, m[2] - u0 * v2,
            m[3] - u1 * v0, m[4] - u1 * v1, m[5] - u1 * v2,
            m[6] - u2 * v0, m[7] - u2 * v1, m[8] - u2 * v2)


def diagonal(d):
    """Diagonal matrix d I."""
    return (d, 0.0, 0.0, 0.0, d, 0.0, 0.0, 0.0, d)


def vec(m, v):
    """m v for a 3-vector v."""
    x, y, z = v
    return (m[0] * x + m[1] * y + m[2] * z, m[3] * x + m[4] * y + m[5] * z, m[6] * x + m[7] * y + m[8] * z)

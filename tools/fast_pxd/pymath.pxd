# C's math functions with the errors of Python's math module, for the compiled build's typed kernels
# (tools/build_fast.py): a module's .pxd that does `cimport pymath as math` calls these for the names
# declared here (math.sin, cos, tan, tanh, exp, sqrt, isfinite; log of one float) and Python's math
# for every other name. Each calls the same C library function Python's math module calls (build_fast
# compiles with -fno-builtin-* for them but sqrt, which IEEE 754 rounds correctly: no constant
# folding, no sin and cos merged into sincos), so the results are the same bits, and raises where
# Python's does (math_1 in CPython's mathmodule.c): a NaN from a number that is not one is
# ValueError("math domain error"); an infinity from a finite number is OverflowError("math range
# error") for exp and ValueError for the others.
from libc cimport math as c


cdef inline double _checked(double x, double r, bint can_overflow) except? -2.0:
    if r != r and x == x:
        raise ValueError("math domain error")
    if c.isinf(r) and c.isfinite(x):
        if can_overflow:
            raise OverflowError("math range error")
        raise ValueError("math domain error")
    return r


cdef inline double sin(double x) except? -2.0:
    return _checked(x, c.sin(x), False)


cdef inline double cos(double x) except? -2.0:
    return _checked(x, c.cos(x), False)


cdef inline double tan(double x) except? -2.0:
    return _checked(x, c.tan(x), False)


cdef inline double tanh(double x) except? -2.0:
    return _checked(x, c.tanh(x), False)


cdef inline double exp(double x) except? -2.0:
    return _checked(x, c.exp(x), True)


cdef inline double log(double x) except? -2.0:
    # Python's math.log of a float: the C library's log for x > 0; 0 and below are ValueError (C's -inf
    # and NaN); inf and NaN pass through
    return _checked(x, c.log(x), False)


cdef inline double sqrt(double x) except? -2.0:
    # correctly rounded (IEEE 754) whichever way the compiler computes it; below 0, ValueError
    return _checked(x, c.sqrt(x), False)


cdef inline bint isfinite(double x) noexcept:
    # Python's math.isfinite: what is no number fails converting to a double (TypeError; an int too
    # large for one, OverflowError), as it does in Python's
    return c.isfinite(x)

# Augmenting declarations for the compiled build (tools/build_fast.py): is_finite and all_finite cpdef, so
# the module's own calls (all_finite, clamp, safe_pwm) are C calls, and math.isfinite the C one through
# pymath.pxd (the argument converted to a double as Python's math does: TypeError for what is no number,
# which is_finite catches as before). Both still return Python's True and False.
cimport pymath as math

cpdef is_finite(x)
cpdef all_finite(values)

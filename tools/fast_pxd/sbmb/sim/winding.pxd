# Types for the compiled build only (tools/build_fast.py): src/sbmb/sim/winding.py's split_4state with its
# floats as C doubles. Its arithmetic is the same operations in the same order (+ - * / round as CPython's;
# no ** here; math.sin/cos/tanh/exp are the C library's through pymath.pxd, with Python's errors), so the
# plant's steps are the same bit for bit; the arguments become doubles at the call (the plant passes
# floats, steps >= 1) and the results are floats.
import cython
cimport pymath as math
from sbmb.sim.plant cimport Plant

ctypedef double (*dfunc)(double) except? -2.0

@cython.locals(sin=dfunc, tanh=dfunc, exp=dfunc, g=cython.double, it=cython.double, i2=cython.double,
               kt=cython.double, ke=cython.double,
               r=cython.double, inv_l=cython.double, b=cython.double, td=cython.double, ws=cython.double,
               tau_e=cython.double, kr=cython.double, to_rate=cython.double, to_wheel=cython.double,
               decay=cython.double, one=cython.double, lean_per_kick=cython.double,
               lag_per_w_dot=cython.double, lean=cython.double, rate=cython.double, w=cython.double,
               i=cython.double, h2=cython.double, h6=cython.double, hh2=cython.double, tau=cython.double,
               lag=cython.double, d=cython.double, a1=cython.double, a2=cython.double, a3=cython.double,
               a4=cython.double, w1=cython.double, w2=cython.double, w3=cython.double, w4=cython.double,
               r1=cython.double, r2=cython.double, r3=cython.double, r4=cython.double, wm=cython.double,
               voltage=cython.double, series_ohm=cython.double, push_torque=cython.double, h=cython.double)
cpdef split_4state(k, x, voltage, series_ohm, push_torque, h, steps)

# the standing plant's IMU motion reads the Plant's slots (SimBoard calls it for a Plant only; this module
# is loaded from the build only with sbmb.sim.plant's)
cpdef imu_motion_4state(Plant plant, height_m)

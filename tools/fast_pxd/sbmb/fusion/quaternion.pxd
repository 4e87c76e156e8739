# Types for the compiled build only (tools/build_fast.py): src/sbmb/fusion/quaternion.py's hot helpers
# with their components as C doubles. Each is the same operations in the same order (+ - * / round as
# CPython's, no fused multiply-add; math.sqrt/sin/cos the C library's through pymath.pxd, with Python's
# errors), so the results are the same bits; the components become doubles at the call (the estimators
# pass floats) and the results are floats.
import cython
cimport pymath as math

@cython.locals(aw=cython.double, ax=cython.double, ay=cython.double, az=cython.double, bw=cython.double,
               bx=cython.double, by=cython.double, bz=cython.double)
cpdef multiply(a, b)

@cython.locals(n=cython.double)
cpdef normalize(q)

@cython.locals(rx=cython.double, ry=cython.double, rz=cython.double, angle=cython.double, s=cython.double)
cpdef from_rotation_vector(rx, ry, rz)

@cython.locals(w=cython.double, x=cython.double, y=cython.double, z=cython.double, vx=cython.double,
               vy=cython.double, vz=cython.double, tx=cython.double, ty=cython.double, tz=cython.double)
cpdef rotate(q, v)

@cython.locals(w=cython.double, x=cython.double, y=cython.double, z=cython.double, xx=cython.double,
               yy=cython.double, zz=cython.double, xy=cython.double, xz=cython.double, yz=cython.double,
               wx=cython.double, wy=cython.double, wz=cython.double)
cpdef to_matrix(q)

# Augmenting declarations for the compiled build (tools/build_fast.py): ImuErrorModel becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.
#
# The Gaussian draws' kernel has its floats as C doubles: the same operations in the same order, with
# math.sqrt/log/cos/sin the C library's through pymath.pxd (Python's errors), so the draws are the same
# bits; rand() (random.Random.random) stays Python's.
import cython
cimport pymath as math

ctypedef double (*dfunc)(double) except? -2.0

@cython.locals(sqrt=dfunc, log=dfunc, cos=dfunc, sin=dfunc, x2pi=cython.double, g2rad=cython.double,
               out=list)
cpdef list _normal_pairs(rand)

cdef class ImuErrorModel:
    cdef dict __dict__
    cdef public object accel_full_scale_g, gyro_full_scale_dps, _accel_lsb, _gyro_lsb, _rng, _densities
    cdef public object mag_noise_ut, gyro_bias_rad_s, accel_bias_m_s2, accel_scale, body_to_chip
    cdef public object mag_hard_iron_ut, mag_soft_iron, mag_field_ned_ut, mounting, alignment
    cpdef _normals(self)
    cpdef chip_values(self, gyr_body, acc_body, mag_body)


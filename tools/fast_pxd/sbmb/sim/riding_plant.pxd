# Types for the compiled build only (tools/build_fast.py): src/sbmb/sim/riding_plant.py's kernels
# (servo_rate, free_rates, free_wheel_speed, rk4_free, motion, hermite_motions) with their floats as C
# doubles. Their arithmetic is the same operations in the same order (+ - * / round as CPython's; the one
# ** stays on Python floats; math.sin/cos/tan/tanh/exp are the C library's through pymath.pxd, with
# Python's errors), so the ride is the same bit for bit; the arguments become doubles at the call (the
# plant passes floats) and the results are floats. Ints passed in come back as floats of the same
# values; rk4_free's current is left a Python object: without the 4-state motor it passes through
# untouched.
import cython
cimport pymath as math

ctypedef double (*dfunc)(double) except? -2.0

@cython.locals(rate=cython.double)
cpdef double servo_rate(double cmd_rad, double steer_rad, double time_constant_s, double max_rate_rad_s)

@cython.locals(cmd=cython.double, tc=cython.double, lim=cython.double, mls=cython.double,
               mf=cython.double, kr=cython.double, u=cython.double, ke=cython.double, visc=cython.double,
               stat=cython.double, inv_ws=cython.double, push=cython.double, c1=cython.double,
               gk11=cython.double, gk12=cython.double, k2=cython.double, inv_i2=cython.double,
               a_u=cython.double, a_v=cython.double, a_f=cython.double, inv_vs=cython.double,
               trail=cython.double, kpsi=cython.double, sr=cython.double, rate=cython.double,
               w=cython.double, tau=cython.double, ts=cython.double)
cpdef (double, double, double, double, double, double) free_rates(
    tuple q, double lean, double p, double w_abs, double d, double v, double psi)

@cython.locals(cmd=cython.double, tc=cython.double, lim=cython.double, mls=cython.double,
               mf=cython.double)
cpdef double free_wheel_speed(tuple q, double p, double w_abs, double d)

@cython.locals(u=cython.double, ke=cython.double, r_total=cython.double, k_t=cython.double,
               tau_e=cython.double, i2=cython.double, decay=cython.double, undecayed=cython.double,
               lean=cython.double, p=cython.double, w_abs=cython.double, d=cython.double, v=cython.double,
               dist=cython.double, north=cython.double, east=cython.double, psi=cython.double,
               h2=cython.double, h6=cython.double, difference=cython.double, impulse=cython.double,
               a1=cython.double, b1=cython.double, c1=cython.double, d1=cython.double, e1=cython.double,
               f1=cython.double, a2=cython.double, b2=cython.double, c2=cython.double, d2=cython.double,
               e2=cython.double, f2=cython.double, a3=cython.double, b3=cython.double, c3=cython.double,
               d3=cython.double, e3=cython.double, f3=cython.double, a4=cython.double, b4=cython.double,
               c4=cython.double, d4=cython.double, e4=cython.double, f4=cython.double,
               v1=cython.double, v2=cython.double, v3=cython.double, v4=cython.double,
               n1=cython.double, n2=cython.double, n3=cython.double, n4=cython.double,
               s1=cython.double, s2=cython.double, s3=cython.double, s4=cython.double,
               psi2=cython.double, psi3=cython.double, psi4=cython.double, a=cython.double, sin=dfunc,
               cos=dfunc,
               b=cython.double, c=cython.double, dd=cython.double, e=cython.double, f=cython.double)
cpdef rk4_free(tuple q, tuple motor, bint four_state, x, double h, Py_ssize_t steps, bint ends)

@cython.locals(tc=cython.double, lim=cython.double, mf=cython.double, mls=cython.double,
               c1=cython.double, gk11=cython.double, gk12=cython.double, k2=cython.double,
               k_t=cython.double, r_w=cython.double, ke=cython.double, visc=cython.double,
               stat=cython.double, trail=cython.double, kpsi=cython.double, k_v_s=cython.double,
               radius=cython.double, r_d=cython.double, resist_n=cython.double, m_eff=cython.double,
               g=cython.double, steer_rate=cython.double, cl=cython.double, sl=cython.double,
               tan_steer=cython.double, psi_rate=cython.double, steer_acc=cython.double,
               rate=cython.double, lean_acc=cython.double, v_dot=cython.double, w=cython.double,
               tau=cython.double, dp=cython.double, traction=cython.double, psi_acc=cython.double,
               wx=cython.double, wy=cython.double, wz=cython.double, ax=cython.double, ay=cython.double,
               h=cython.double, lateral=cython.double, ch=cython.double, sh=cython.double,
               cr=cython.double, sr=cython.double, sin=dfunc, cos=dfunc, tanh=dfunc)
cpdef motion(tuple k, bint held, double cmd, double u, double series, double push, double u_d,
             double series_d, double lean, double p, double w_abs, double steer, double v, double psi,
             double height_m)

@cython.locals(cmd=cython.double, u=cython.double, series=cython.double, push=cython.double,
               u_d=cython.double, series_d=cython.double, l0=cython.double, p0=cython.double,
               w0=cython.double, d0=cython.double, v0=cython.double, psi0=cython.double,
               dl0=cython.double, dp0=cython.double, dw0=cython.double, dd0=cython.double,
               dv0=cython.double, dpsi0=cython.double, l1=cython.double, p1=cython.double,
               w1=cython.double, d1=cython.double, v1=cython.double, psi1=cython.double,
               dl1=cython.double, dp1=cython.double, dw1=cython.double, dd1=cython.double,
               dv1=cython.double, dpsi1=cython.double, t=cython.double, s=cython.double,
               s2=cython.double, s3=cython.double, a0=cython.double, a1=cython.double, b0=cython.double,
               b1=cython.double)
cpdef hermite_motions(tuple k, tuple inputs, double push_until, tuple x0, tuple f0, tuple x1, tuple f1,
                      double t0, double h, double before, instants, double height_m, list motions)

# RidingPlant as an extension type: the attributes its __init__ sets are slots (Python objects: what is
# stored is read back), `__dict__` keeps every other attribute assignable.
cdef class RidingPlant:
    cdef dict __dict__
    cdef public object c, drive, servo, frame_inertia_kg_m2, m12, c1_12, g_k0_11, g_k0_12, k2_12
    cdef public object steer_row, wheelbase_m, trail_m, cos_lambda, _k_psi, four_state, max_dt_s
    cdef public object viscous_n_m_s, static_n_m, x, _constants, _motion_constants, source_v, series_ohm
    cdef public object drive_source_v, drive_series_ohm, steer_cmd_rad, held, _push_torque_n_m
    cdef public object push_until_s, t_s, _rate_x, _rate_cmd, _rate_held, _rate, _rates_key, _rates
    cpdef _electrical_transient(self, h)
    cpdef _lean_momentum_rate(self, lean, sin_lean, steer, steer_rate, tan_steer, v, w)
    cpdef _rates_now(self)
    cpdef _rk4_fast(self, h, steps, ends=*)
    cpdef _settled_current_a(self, wheel_speed_rad_s)
    cpdef _wheel_torque_n_m(self, w)
    cpdef accelerations(self)
    cpdef advance(self, duration_s)
    cpdef imu_motion(self, height_m)
    cpdef lean_rate_rad_s(self)
    cpdef steer_rate_rad_s(self, steer_rad)
    cpdef steer_torque_n_m(self)
    cpdef yaw_rate_rad_s(self)


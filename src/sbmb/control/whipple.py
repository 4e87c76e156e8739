"""The linearized Whipple-Carvallo bicycle (Meijaard, Papadopoulos, Ruina, Schwab 2007), pure Python.

    M q'' + v C1 q' + (g K0 + v^2 K2) q = f

q = (lean phi [rad], steer delta [rad]), f = (lean torque T_phi [N m], steer torque T_delta [N m]), v the
forward speed of the rear contact point [m/s], g gravity [m/s^2]. Linearized about upright, straight,
constant-speed rolling; valid for small lean and steer (a few degrees to about 10 deg of lean, 0.2 rad of
steer), no tyre slip, knife-edge wheels rolling on flat level ground.

Axes and signs (the paper's, and the bike's FRD body frame at zero lean): origin at the rear wheel's
ground contact, x forward, y right, z down; every z of a body's centre of mass above the ground is
negative. phi > 0: right side down (roll about x, as `lean_rad` everywhere in sbmb). delta > 0: the bars
turned to the right (rotation about the steer axis, which points down and forward, tilted back from
vertical by the steer-axis tilt lambda). T_phi > 0 rolls the rear frame to the right; T_delta > 0 turns
the bars to the right. A bike turning right (delta > 0) at speed leans right (phi > 0) in the steady turn.

The four bodies (`[geometry]` keys; x, z of each centre of mass, inertia about it in body axes parallel to
x, y, z): rear wheel R (radius, mass, ixx = izz, iyy the spin axis), rear frame B (the frame with everything
rigidly on it; on a reaction-wheel bike the wheel and its motor count as rigid masses here, the wheel's spin
inertia about its own axis stays in [bike] i2_kg_m2), front frame H (fork and bars), front wheel F.
`canonical_matrices` is our own code after the paper's Appendix A (its equations A1-A24).
"""

import math

GEOMETRY_KEYS = (
    "wheelbase_m", "trail_m", "steer_axis_tilt_rad",
    "rear_wheel_radius_m", "rear_wheel_mass_kg", "rear_wheel_ixx_kg_m2", "rear_wheel_iyy_kg_m2",
    "rear_frame_x_m", "rear_frame_z_m", "rear_frame_mass_kg", "rear_frame_ixx_kg_m2", "rear_frame_iyy_kg_m2",
    "rear_frame_izz_kg_m2", "rear_frame_ixz_kg_m2",
    "front_frame_x_m", "front_frame_z_m", "front_frame_mass_kg", "front_frame_ixx_kg_m2",
    "front_frame_iyy_kg_m2", "front_frame_izz_kg_m2", "front_frame_ixz_kg_m2",
    "front_wheel_radius_m", "front_wheel_mass_kg", "front_wheel_ixx_kg_m2", "front_wheel_iyy_kg_m2",
)


class WholeBike:
    """Mass properties of the whole bike and of its front assembly (paper eq. A1-A17), SI units.

    mass_kg, x_m, z_m: the whole bike's mass and centre of mass; txx, txz, tzz: its inertia about the rear
    contact point [kg m^2]; front_*: the front assembly (front frame and wheel); u_front_m: the front
    assembly's centre of mass ahead of the steer axis; i_ll, i_lx, i_lz: the front assembly's inertia about
    the steer axis and its products with x and z; mu: trail over wheelbase, times cos(lambda);
    s_rear, s_front: the wheels' spin angular momentum per unit speed (iyy / radius).
    """

    def __init__(self, geometry):
        gm = geometry
        w, c, lam = gm.wheelbase_m, gm.trail_m, gm.steer_axis_tilt_rad
        m_r, m_b, m_h, m_f = (gm.rear_wheel_mass_kg, gm.rear_frame_mass_kg, gm.front_frame_mass_kg,
                              gm.front_wheel_mass_kg)
        r_r, r_f = gm.rear_wheel_radius_m, gm.front_wheel_radius_m
        x_b, z_b, x_h, z_h = gm.rear_frame_x_m, gm.rear_frame_z_m, gm.front_frame_x_m, gm.front_frame_z_m
        # The wheels' inertia about z equals that about x (rotationally symmetric wheels).
        i_rxx, i_fxx = gm.rear_wheel_ixx_kg_m2, gm.front_wheel_ixx_kg_m2

        self.mass_kg = m = m_r + m_b + m_h + m_f
        self.x_m = (x_b * m_b + x_h * m_h + w * m_f) / m
        self.z_m = (-r_r * m_r + z_b * m_b + z_h * m_h - r_f * m_f) / m
        self.txx = (i_rxx + gm.rear_frame_ixx_kg_m2 + gm.front_frame_ixx_kg_m2 + i_fxx
                    + m_r * r_r ** 2 + m_b * z_b ** 2 + m_h * z_h ** 2 + m_f * r_f ** 2)
        self.txz = (gm.rear_frame_ixz_kg_m2 + gm.front_frame_ixz_kg_m2 - m_b * x_b * z_b - m_h * x_h * z_h
                    + m_f * w * r_f)
        self.tzz = (i_rxx + gm.rear_frame_izz_kg_m2 + gm.front_frame_izz_kg_m2 + i_fxx
                    + m_b * x_b ** 2 + m_h * x_h ** 2 + m_f * w ** 2)

        self.front_mass_kg = m_a = m_h + m_f
        self.front_x_m = x_a = (x_h * m_h + w * m_f) / m_a
        self.front_z_m = z_a = (z_h * m_h - r_f * m_f) / m_a
        a_xx = gm.front_frame_ixx_kg_m2 + i_fxx + m_h * (z_h - z_a) ** 2 + m_f * (r_f + z_a) ** 2
        a_xz = gm.front_frame_ixz_kg_m2 - m_h * (x_h - x_a) * (z_h - z_a) + m_f * (w - x_a) * (r_f + z_a)
        a_zz = gm.front_frame_izz_kg_m2 + i_fxx + m_h * (x_h - x_a) ** 2 + m_f * (w - x_a) ** 2
        sl, cl = math.sin(lam), math.cos(lam)
        self.u_front_m = u_a = (x_a - w - c) * cl - z_a * sl
        self.i_ll = m_a * u_a ** 2 + a_xx * sl ** 2 + 2.0 * a_xz * sl * cl + a_zz * cl ** 2
        self.i_lx = -m_a * u_a * z_a + a_xx * sl + a_xz * cl
        self.i_lz = m_a * u_a * x_a + a_xz * sl + a_zz * cl
        self.mu = c / w * cl
        self.s_rear = gm.rear_wheel_iyy_kg_m2 / r_r
        self.s_front = gm.front_wheel_iyy_kg_m2 / r_f
        self.s_front_assembly = m_a * u_a + self.mu * m * self.x_m  # S_A of the paper


def canonical_matrices(geometry, g_m_s2):
    """(M, C1, K0, K2), each a 2x2 tuple of float tuples, rows and columns (lean, steer).

    `geometry` is anything with the GEOMETRY_KEYS as attributes (the `[geometry]` section of the params).
    The matrices do not depend on g_m_s2 (K0 is per unit g; g multiplies it in the equation): it is taken
    so that every caller states the gravity its equation uses.
    """
    b = WholeBike(geometry)
    w, lam = geometry.wheelbase_m, geometry.steer_axis_tilt_rad
    sl, cl = math.sin(lam), math.cos(lam)
    mu, s_t, s_f, s_a = b.mu, b.s_rear + b.s_front, b.s_front, b.s_front_assembly
    m_z = b.mass_kg * b.z_m

    m_pd = b.i_lx + mu * b.txz
    M = ((b.txx, m_pd), (m_pd, b.i_ll + 2.0 * mu * b.i_lz + mu ** 2 * b.tzz))
    K0 = ((m_z, -s_a), (-s_a, -s_a * sl))
    K2 = ((0.0, (s_t - m_z) * cl / w), (0.0, (s_a + s_f * sl) * cl / w))
    C1 = ((0.0, mu * s_t + s_f * cl + b.txz * cl / w - mu * m_z),
          (-(mu * s_t + s_f * cl), b.i_lz * cl / w + mu * (s_a + b.tzz * cl / w)))
    return M, C1, K0, K2


def with_rotor_locked(geometry, rotor_spin_inertia_kg_m2):
    """The geometry with a reaction wheel (spin axis along x) locked to the rear frame: its spin inertia
    added to the rear frame's ixx. This is the bike as one rigid frame, the standing model's view."""
    return _Overlay(geometry, rear_frame_ixx_kg_m2=geometry.rear_frame_ixx_kg_m2 + rotor_spin_inertia_kg_m2)


class _Overlay:
    def __init__(self, base, **changes):
        for key in GEOMETRY_KEYS:
            setattr(self, key, changes.get(key, getattr(base, key)))

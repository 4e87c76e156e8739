"""The drive motor on the rear wheel and the bike's forward motion, from the [drive] and [geometry]
configuration (MicroPython-safe; the simulated plant, the speed estimate and the drive command share it).

A DC gear motor without inductance, seen at the rear wheel (gear ratio G, wheel radius r):

    i = (U - k v / r) / (R + R_series)          k = G k_motor = (U_nominal - R I_free) / w_free_wheel
    m_eff v' = k i / r - F_resist(v)            R = U_nominal / I_stall
    F_resist = (k I_free / r + C_rr m g) tanh(v / V_STICTION)

The free-run current is what the gearbox's friction costs (so the model free-runs at the rated speed);
m_eff adds the wheels' spin inertia and the rotor's, multiplied by G^2, over r^2 to the bike's mass.
"""

import math

from sbmb.control.plant_constants import RPM_TO_RAD_S

# Width of the smoothed sign of the resisting force [m/s]: tanh reaches 76 % at this speed.
V_STICTION_M_S = 0.01


class DriveConstants:
    """The drive in SI units at the rear wheel."""

    def __init__(self, params):
        from sbmb.control.whipple import WholeBike  # at construction only: a Pico drops it after start

        d, gm = params.drive, params.geometry
        self.wheel_radius_m = gm.rear_wheel_radius_m
        self.mass_kg = WholeBike(gm).mass_kg
        self.resistance_ohm = d.nominal_voltage_v / d.stall_current_a
        self.stall_current_a = d.stall_current_a
        free_speed_wheel = d.free_run_speed_rpm * RPM_TO_RAD_S / d.gear_ratio
        self.k_v_s = (d.nominal_voltage_v - self.resistance_ohm * d.free_run_current_a) / free_speed_wheel
        if self.k_v_s <= 0.0:
            raise ValueError("drive: free_run_current_a x (nominal_voltage_v / stall_current_a) must stay "
                             "below nominal_voltage_v")
        r = self.wheel_radius_m
        self.effective_mass_kg = self.mass_kg + (
            gm.rear_wheel_iyy_kg_m2 + d.gear_ratio ** 2
            * d.rotor_inertia_kg_m2) / r ** 2 + gm.front_wheel_iyy_kg_m2 / gm.front_wheel_radius_m ** 2
        self.resist_force_n = (self.k_v_s * d.free_run_current_a / r
                               + d.rolling_resistance * self.mass_kg * params.bike.g_m_s2)

    def current_a(self, source_v, series_ohm, speed_m_s):
        """Motor current [A] at this forward speed, fed by source_v [V] through series_ohm [ohm]."""
        return (source_v - self.k_v_s * speed_m_s / self.wheel_radius_m) / (self.resistance_ohm + series_ohm)

    def resisting_sign(self, speed_m_s):
        """The smoothed sign of a force that opposes the motion (tanh of the speed over V_STICTION_M_S)."""
        return math.tanh(speed_m_s / V_STICTION_M_S)

    def resisting_force_n(self, speed_m_s):
        return self.resist_force_n * self.resisting_sign(speed_m_s)

    def acceleration(self, source_v, series_ohm, speed_m_s, extra_per_kg=None):
        """Forward acceleration [m/s^2] on flat ground; with extra_per_kg [N/kg], less that much more
        resisting force per kg (times the resisting sign). One call, the sign's tanh computed once:
        the speed estimate integrates it several times a period, on a Pico too."""
        r, k = self.wheel_radius_m, self.k_v_s
        sign = math.tanh(speed_m_s / V_STICTION_M_S)  # resisting_sign
        traction = k * ((source_v - k * speed_m_s / r) / (self.resistance_ohm + series_ohm)) / r  # current_a
        accel = (traction - self.resist_force_n * sign) / self.effective_mass_kg
        return accel if extra_per_kg is None else accel - extra_per_kg * sign

    def voltage_v(self, speed_m_s, accel_m_s2=0.0, extra_resist_n=0.0):
        """Terminal voltage [V] that drives the bike at this speed and acceleration on flat ground (the
        drive's feedforward; accel 0: the voltage that holds the speed), against extra_resist_n [N] more
        resisting force than the model's."""
        r = self.wheel_radius_m
        sign = self.resisting_sign(speed_m_s)
        force = (self.resist_force_n + extra_resist_n) * sign + self.effective_mass_kg * accel_m_s2
        return self.k_v_s * speed_m_s / r + self.resistance_ohm * force * r / self.k_v_s

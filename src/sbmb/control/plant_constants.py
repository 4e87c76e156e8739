"""Constants of the plant derived from the bike configuration (thesis eq. 5.11-5.12, appendix IX).

Pure Python (MicroPython-safe once the numbers exist): the sim, the models and the wheel-speed estimate
share them.
"""

import math

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
KG_CM_TO_N_M = 9.80665e-2  # 1 kg-force x 1 cm


class PlantConstants:
    """Derived constants in SI units.

    inertia_total_kg_m2  It = I1 + m1 l1^2 + I2 + m2 (l1+l2)^2 + I3 + m3 (l1+l2)^2: the whole bike about
                         pivot A with the wheel locked to the frame
    lean_inertia_kg_m2   what the lean equation divides by: It - I2, the frame with the wheel's mass but
                         without its spin inertia (angular momentum about A: (It - I2) lean' + I2 (lean' + w),
                         whose rate is the gravity torque alone). The thesis's eq. 5.7 divides by It, which
                         breaks that balance; `as_in_thesis=True` reproduces it (eq. 5.25's numbers).
    gravity_torque_n_m   M g = (m1 l1 + (m2 + m3)(l1 + l2)) g: torque per unit sin(lean)
    wheel_inertia_kg_m2  I2
    resistance_ohm       R = U_nominal / I_stall (or the configured measured value)
    k_e_v_s              back-EMF constant; k_t_n_m_a the torque constant, equal to it (SI units: the power
                         k_t i the winding turns into torque is the power k_e w i the back-EMF absorbs): from
                         the free-run point, (U - R I_free) / w_free (the thesis, "back_emf"), or from the
                         stall torque / stall current ("stall_torque")
    free_run_speed_rad_s the free-run speed that constant implies at the nominal voltage, (U - R I_free) /
                         k_e:
                         the datasheet's with "back_emf" (free_run_speed_datasheet_rad_s), lower with the
                         datasheet's stronger stall torque
    no_load_speed_rad_s  that free-run speed scaled to the supply voltage: the wheel's limit
    """

    def __init__(self, params, as_in_thesis=False):
        b, m = params.bike, params.motor
        lw = b.l1_m + b.l2_m
        self.inertia_total_kg_m2 = (
            b.i1_kg_m2 + b.m1_kg * b.l1_m ** 2 + b.i2_kg_m2 + b.m2_kg * lw ** 2 + b.i3_kg_m2
            + b.m3_kg * lw ** 2
        )
        self.gravity_torque_n_m = (b.m1_kg * b.l1_m + (b.m2_kg + b.m3_kg) * lw) * b.g_m_s2
        self.wheel_inertia_kg_m2 = b.i2_kg_m2
        self.as_in_thesis = as_in_thesis
        self.lean_inertia_kg_m2 = (self.inertia_total_kg_m2 if as_in_thesis else self.inertia_total_kg_m2
                                   - b.i2_kg_m2)
        self.resistance_ohm = (m.resistance_ohm if m.resistance_ohm is not None
                               else m.nominal_voltage_v / m.stall_current_a)
        self.free_run_speed_datasheet_rad_s = m.free_run_speed_rpm * RPM_TO_RAD_S
        free_emf_v = m.nominal_voltage_v - self.resistance_ohm * m.free_run_current_a
        back_emf_k = free_emf_v / self.free_run_speed_datasheet_rad_s
        self.stall_torque_datasheet_n_m = m.stall_torque_kg_cm * KG_CM_TO_N_M
        self.stall_torque_from_k_n_m = back_emf_k * m.stall_current_a
        if m.torque_constant_from == "stall_torque":
            back_emf_k = self.stall_torque_datasheet_n_m / m.stall_current_a
        self.k_e_v_s = self.k_t_n_m_a = back_emf_k
        free_speed = free_emf_v / back_emf_k
        self.free_run_speed_rad_s = free_speed
        self.inductance_h = m.inductance_h
        self.viscous_friction_n_m_s = m.viscous_friction_n_m_s
        self.static_friction_n_m = m.static_friction_n_m
        self.voltage_max_v = params.actuator.supply_voltage_v
        self.pwm_max = params.actuator.pwm_max
        self.no_load_speed_rad_s = free_speed * self.voltage_max_v / m.nominal_voltage_v
        self.g_m_s2 = b.g_m_s2

    def letters(self):
        """The thesis's a..f of eq. 5.24 (A = [[0,1,0],[a,0,b],[c,0,d]], B = [0,e,f]), with J the lean
        inertia (It in the thesis, It - I2 here unless as_in_thesis).

        Eq. 5.23 prints b = k^2/(R I2) and f = k/(R I2) - k/(R It); the numbers of eq. 5.25 (and the
        physics) need b = k^2/(R J) and f = k/(R I2) + k/(R J), which is what appendix IX computes.
        """
        it, i2, r = self.lean_inertia_kg_m2, self.wheel_inertia_kg_m2, self.resistance_ohm
        kt, ke = self.k_t_n_m_a, self.k_e_v_s
        a = self.gravity_torque_n_m / it
        return {
            "a": a,
            "b": kt * ke / (r * it),
            "c": -a,
            "d": -kt * ke / (r * i2) - kt * ke / (r * it),
            "e": -kt / (r * it),
            "f": kt / (r * i2) + kt / (r * it),
        }

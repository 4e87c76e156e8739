"""The riding bike's plant: lean, reaction wheel, servo-held steer, drive motor and ground path
(pure Python floats, fixed-step RK4; the plant protocol of docs/architecture.md).

Lean: the first row of the Whipple-Carvallo equations (Meijaard et al. 2007; `sbmb.control.whipple`,
[geometry], whose rear frame carries the reaction wheel and its motor as rigid masses but not the
wheel's spin inertia) with the steer delta imposed by the servo, so the second row (the steer torque
the servo supplies) drops out. The reaction wheel's motor torque tau acts on the wheel and, reacted, on
the rear frame about the roll axis (the design model of sbmb.control.riding_design). The second row
is what the servo must supply to impose the steer (`steer_torque_n_m`, + turns the bars right), with
the lean row's nonlinear terms:

    T_delta = M_sl lean'' + M_ss delta'' + v (C1_sl lean' + C1_ss delta') + g K0_sl sin(lean) + g K0_ss delta
              + v^2 K2_ss tan(delta)


    Mf lean'' + M_ls delta'' + v C1_ls delta' + g K0_ll sin(lean) + g K0_ls delta + v^2 K2_ls tan(delta)
        = -tau + push
    I2 (lean' + w)' = tau          tau = k_t i - friction(w), i = (U - k_e w) / R (3-state: no friction)

Nonlinear terms kept: gravity sin(lean); the turn's centripetal and wheel-gyroscopic roll torque with the
kinematic yaw rate of a leaned, steered bike, v tan(delta) cos(lambda) / (w cos(lean)), times the CoM's
lever arm cos(lean) (the cosines cancel: v^2 K2_ls tan(delta)). The lean momentum p = Mf lean' +
M_ls delta' and the wheel's absolute rate W = lean' + w are integrated, so the lean rate follows the
servo's (first-order) rate jumps exactly.
4-state motor (inductance L, viscous and static friction): the winding's time constant L / R (0.3 ms)
is far below the 10 ms physics step, so RK4 carries the mechanics with the current settled at
(U - k_e w) / R, and the electrical transient is solved exactly for each step with w held: the current
relaxes as i_settled + (i0 - i_settled) exp(-t R / L), and the torque of that decaying difference,
k_t (i0 - i_settled) (L / R) (1 - exp(-h R / L)), is given to frame and wheel at the step's start.
Servo: delta' = clamp((delta_cmd - delta) / T, +-max rate), delta_cmd within the servo's range
(sbmb.control.steer_servo). Drive: sbmb.control.drive (forward speed, rolling resistance).
Ground path (NED, heading psi from north, + = right turn):
    psi' = (v tan(delta) cos(lambda) / cos(lean) + c cos(lambda) delta') / w,  x' = v cos psi,  y' = v sin psi

At v = 0 with the bars held these are the standing plant's equations (sbmb.sim.plant) with its lean
inertia It - I2 and gravity torque M g taken from [geometry] as Mf and -g K0_ll (equal when [geometry]
matches [bike], as the prototype's estimate does to 0.01 %).

Where it holds (docs/architecture.md): flat level ground; no tyre slip (lateral acceleration v psi' well
below the tyres' grip, about 0.5 g); lean within the fall limit (25 deg); steer up to about 20 deg (the
coupling terms M_ls, C1_ls, K0_ls are linear in delta); forward or backward at a few m/s. Forward speed
is decoupled from the lean (no pitch, load transfer or drag). Not modelled: the rear frame's pitch, the
reaction wheel's gyroscopic pitch and yaw torques (the ground takes them), the servo's torque limit and
backlash (the torque it would need is computed, not limited), the drive's inductance.
"""

import math

from sbmb.control.drive import V_STICTION_M_S, DriveConstants
from sbmb.control.model import W_STICTION_RAD_S
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.steer_servo import SteerServo
from sbmb.control.whipple import canonical_matrices

# State layout (one tuple): lean [rad], lean momentum p [kg m^2/s], rotor's absolute rate W [rad/s],
# steer [rad], forward speed [m/s], distance [m], north [m], east [m], heading [rad], motor current [A].
_N_STATES = 10


class RidingPlant:
    """The riding bike from its configuration (the truth). `physics_rate_hz`: RK4 steps per second."""

    has_drive = True
    has_steer = True

    def __init__(self, params, physics_rate_hz, lean_rad=0.0, speed_m_s=0.0):
        self.c = c = PlantConstants(params)
        self.drive = DriveConstants(params)
        self.servo = SteerServo(params)
        gm = params.geometry
        g = params.bike.g_m_s2
        m, c1, k0, k2 = canonical_matrices(gm, g)
        self.frame_inertia_kg_m2, self.m12 = m[0]  # Mf (without the wheel's spin inertia), M_ls
        self.c1_12 = c1[0][1]
        self.g_k0_11, self.g_k0_12 = g * k0[0][0], g * k0[0][1]
        self.k2_12 = k2[0][1]
        self.steer_row = (m[1][0], m[1][1], c1[1][0], c1[1][1], g * k0[1][0], g * k0[1][1], k2[1][1])
        self.wheelbase_m = gm.wheelbase_m
        self.trail_m = gm.trail_m
        self.cos_lambda = math.cos(gm.steer_axis_tilt_rad)
        # yaw rate per v tan(steer) / cos(lean) + trail steer'
        self._k_psi = self.cos_lambda / self.wheelbase_m
        self.four_state = params.sim.plant == "4state"
        self.max_dt_s = 1.0 / physics_rate_hz
        # the 4-state motor's friction; the 3-state motor has none
        self.viscous_n_m_s = c.viscous_friction_n_m_s if self.four_state else 0.0
        self.static_n_m = c.static_friction_n_m if self.four_state else 0.0
        self.x = (lean_rad, 0.0, 0.0, 0.0, speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0)
        dr, sv = self.drive, self.servo
        self._constants = (  # what _rk4_fast needs of the bike, as it needs it
            sv.time_constant_s, sv.max_rate_rad_s, self.frame_inertia_kg_m2, self.m12, self.c1_12,
            self.g_k0_11,
            self.g_k0_12, self.k2_12, c.k_t_n_m_a, c.resistance_ohm, c.k_e_v_s, self.viscous_n_m_s,
            self.static_n_m,
            1.0 / W_STICTION_RAD_S, c.wheel_inertia_kg_m2, 1.0 / c.wheel_inertia_kg_m2, self.trail_m,
            self.cos_lambda / self.wheelbase_m, dr.k_v_s / dr.wheel_radius_m, dr.resistance_ohm,
            dr.effective_mass_kg,
            dr.resist_force_n / dr.effective_mass_kg, 1.0 / V_STICTION_M_S, c.inductance_h)
        self._motion_constants = (  # what motion() needs of the bike
            sv.time_constant_s, sv.max_rate_rad_s, self.frame_inertia_kg_m2, self.m12, self.c1_12,
            self.g_k0_11, self.g_k0_12, self.k2_12, c.k_t_n_m_a, c.resistance_ohm, c.k_e_v_s,
            self.viscous_n_m_s, self.static_n_m, self.trail_m, self._k_psi, dr.k_v_s, dr.wheel_radius_m,
            dr.resistance_ohm, dr.resist_force_n, dr.effective_mass_kg, c.g_m_s2)
        self.source_v = self.series_ohm = 0.0
        self.drive_source_v = self.drive_series_ohm = 0.0
        self.steer_cmd_rad = 0.0
        self.held = False  # True: held still by hand (lean and speed fixed, the wheel free)
        self._push_torque_n_m = 0.0
        self.push_until_s = -1.0
        self.t_s = 0.0
        self._rate_x = self._rate_cmd = self._rate_held = None
        self._rate = 0.0
        self._rates_key = self._rates = None  # _rates_now's

    # --- inputs (held over each advance call) ---
    def set_wheel_drive(self, source_v, series_ohm):
        """The wheel motor's source: terminal voltage = source_v - series_ohm * current."""
        self.source_v, self.series_ohm = source_v, series_ohm

    def set_drive_drive(self, source_v, series_ohm):
        """The drive motor's source, as set_wheel_drive."""
        self.drive_source_v, self.drive_series_ohm = source_v, series_ohm

    def set_steer_command_rad(self, steer_rad):
        """The servo's commanded steer [rad, + = right]; the servo stops at its range."""
        self.steer_cmd_rad = self.servo.clamp(steer_rad)

    def push(self, torque_n_m, duration_s):
        """An external torque [N m] on the frame (positive increases the lean) from now for duration_s."""
        self._push_torque_n_m = torque_n_m
        self.push_until_s = self.t_s + duration_s

    # --- what the bike does ---
    def steer_rate_rad_s(self, steer_rad):
        """The servo's steer rate [rad/s] at this steer angle (lag toward the command, rate-limited)."""
        s = self.servo
        return servo_rate(self.steer_cmd_rad, steer_rad, s.time_constant_s, s.max_rate_rad_s)

    def lean_rate_rad_s(self):
        """lean' [rad/s] now (the board asks for it and the wheel speed many times per step: kept until
        the state, the servo command or the hold changes)."""
        x = self.x
        if x is not self._rate_x or self.steer_cmd_rad != self._rate_cmd or self.held != self._rate_held:
            self._rate_x, self._rate_cmd, self._rate_held = x, self.steer_cmd_rad, self.held
            self._rate = (0.0 if self.held
                          else (x[1] - self.m12 * self.steer_rate_rad_s(x[3])) / self.frame_inertia_kg_m2)
        return self._rate

    @property
    def wheel_speed_rad_s(self):
        """Reaction wheel relative to the frame [rad/s]."""
        return self.x[2] - self.lean_rate_rad_s()

    def wheel_current_a(self):
        if self.four_state:
            return self.x[9]
        return self._settled_current_a(self.wheel_speed_rad_s)

    def _settled_current_a(self, wheel_speed_rad_s):
        c = self.c
        return (self.source_v - c.k_e_v_s * wheel_speed_rad_s) / (c.resistance_ohm + self.series_ohm)

    def drive_current_a(self):
        return self.drive.current_a(self.drive_source_v, self.drive_series_ohm, self.x[4])

    @property
    def rear_wheel_angle_rad(self):
        """How far the rear wheel has turned [rad] (distance over its radius)."""
        return self.x[5] / self.drive.wheel_radius_m

    def yaw_rate_rad_s(self):
        x = self.x
        steer_rate = self.steer_rate_rad_s(x[3])
        return ((x[4] * math.tan(x[3]) / math.cos(x[0])
                 + self.trail_m * steer_rate) * self.cos_lambda / self.wheelbase_m)

    def truth(self):
        """The true state for logs (SI)."""
        x = self.x
        return {"lean_rad": x[0], "lean_rate_rad_s": self.lean_rate_rad_s(),
                "wheel_speed_rad_s": self.wheel_speed_rad_s,
                "steer_rad": x[3], "speed_m_s": x[4], "x_m": x[6], "y_m": x[7], "heading_rad": x[8],
                "yaw_rate_rad_s": self.yaw_rate_rad_s(),
                "rear_wheel_angle_rad": self.rear_wheel_angle_rad,
                "steer_torque_n_m": self.steer_torque_n_m()}

    def accelerations(self):
        """(lean'' [rad/s^2], steer'' [rad/s^2]) now: steer'' of the servo's lag (0 while its rate
        limit holds), lean'' from the lean row with it."""
        x = self.x
        lean, steer, v = x[0], x[3], x[4]
        steer_rate, servo = self.steer_rate_rad_s(steer), self.servo
        steer_acc = 0.0 if abs(steer_rate) >= servo.max_rate_rad_s else -steer_rate / servo.time_constant_s
        if self.held:
            return 0.0, steer_acc
        rate = self.lean_rate_rad_s()
        dp = self._lean_momentum_rate(lean, math.sin(lean), steer, steer_rate, math.tan(steer), v,
                                      x[2] - rate)
        return (dp - self.m12 * steer_acc) / self.frame_inertia_kg_m2, steer_acc

    def steer_torque_n_m(self):
        """The torque about the steer axis [N m, + turns the bars right] the servo supplies now to
        impose the steer: the Whipple steer row (module docstring)."""
        m21, m22, c21, c22, gk21, gk22, k22 = self.steer_row
        x = self.x
        lean, steer, v = x[0], x[3], x[4]
        lean_acc, steer_acc = self.accelerations()
        rates = c21 * self.lean_rate_rad_s() + c22 * self.steer_rate_rad_s(steer)
        return (m21 * lean_acc + m22 * steer_acc + v * rates + gk21 * math.sin(lean) + gk22 * steer
                + k22 * v * v * math.tan(steer))

    def imu_motion(self, height_m):
        """True (gyr [rad/s], specific force [m/s^2], both body FRD, at an IMU height_m above the rear
        contact point; attitude quaternion body->NED). Body = heading, then lean (no pitch): the kernel
        motion() at the state and inputs now."""
        x = self.x
        return motion(self._motion_constants, self.held, self.steer_cmd_rad, self.source_v, self.series_ohm,
                      self._push_torque_n_m if self.t_s < self.push_until_s else 0.0, self.drive_source_v,
                      self.drive_series_ohm, x[0], x[1], x[2], x[3], x[4], x[8], height_m)

    def _wheel_torque_n_m(self, w):
        """The reaction-wheel motor's torque at wheel speed w, its current settled."""
        tau = self.c.k_t_n_m_a * self._settled_current_a(w) - self.viscous_n_m_s * w
        if self.static_n_m:
            tau -= self.static_n_m * math.tanh(w / W_STICTION_RAD_S)
        return tau

    def _lean_momentum_rate(self, lean, sin_lean, steer, steer_rate, tan_steer, v, w):
        """p' [N m]: the lean row's torques (frame free)."""
        push = self._push_torque_n_m if self.t_s < self.push_until_s else 0.0
        return (push - self._wheel_torque_n_m(w) - v * self.c1_12 * steer_rate - self.g_k0_11 * sin_lean
                - self.g_k0_12 * steer - self.k2_12 * v * v * tan_steer)

    # --- integration ---
    def _derivatives(self, x):
        lean, p, w_abs, steer, v, _, _, _, psi, _ = x
        steer_rate = self.steer_rate_rad_s(steer)
        held = self.held
        rate = 0.0 if held else (p - self.m12 * steer_rate) / self.frame_inertia_kg_m2
        w = w_abs - rate
        tan_steer = math.tan(steer)
        if held:
            dp = dv = 0.0
        else:
            dp = self._lean_momentum_rate(lean, math.sin(lean), steer, steer_rate, tan_steer, v, w)
            dv = self.drive.acceleration(self.drive_source_v, self.drive_series_ohm, v)
        psi_rate = ((v * tan_steer / math.cos(lean)
                     + self.trail_m * steer_rate) * self.cos_lambda / self.wheelbase_m)
        return (rate, dp, self._wheel_torque_n_m(w) / self.c.wheel_inertia_kg_m2, steer_rate, dv, v,
                v * math.cos(psi), v * math.sin(psi), psi_rate, 0.0)

    def advance(self, duration_s):
        """Integrates over duration_s (inputs held) with RK4 steps no longer than max_dt_s."""
        steps = max(1, int(math.ceil(duration_s / self.max_dt_s - 1e-9)))
        h = duration_s / steps
        if not self.held:
            self.x = self._rk4_fast(h, steps)
        else:
            for _ in range(steps):
                transient = self._electrical_transient(h) if self.four_state else None
                self.x = self._rk4_generic(h)
                if transient is not None:
                    self.x = self.x[:9] + (self._settled_current_a(self.wheel_speed_rad_s) + transient,)
        self.t_s += duration_s

    def advance_sampled(self, duration_s, instants, height_m):
        """advance(duration_s), and the IMU's motion (imu_motion) at each instant inside it, taken from the
        front of the sorted list `instants`: [(t, gyr, acc, q)]. Dense output: the state at an instant is
        the cubic Hermite interpolant of its step's two ends and their rates (error O(h^4), within the
        RK4 step's own); held still by hand, a side step from the step's start."""
        steps = max(1, int(math.ceil(duration_s / self.max_dt_s - 1e-9)))
        h = duration_s / steps
        t_start, t_end, motions = self.t_s, self.t_s + duration_s, []
        inputs = (self.steer_cmd_rad, self.source_v, self.series_ohm, self._push_torque_n_m,
                  self.drive_source_v, self.drive_series_ohm)
        for k in range(steps):
            t0 = t_start + k * h
            if not instants or instants[0] >= t_end - 1e-9 or instants[0] >= t0 + h and k < steps - 1:
                self.advance(h)
                continue
            if self.held:
                self._sample_by_side_steps(t_start, k, h, instants, motions, height_m)
                continue
            x1, x0, f0, f1 = self._rk4_fast(h, 1, ends=True)
            hermite_motions(self._motion_constants, inputs, self.push_until_s, x0, f0, x1, f1, t0, h,
                            min(t0 + h, t_end) - 1e-9, instants, height_m, motions)
            self.x, self.t_s = x1, t0 + h
        self.t_s = t_end
        return motions

    def _sample_by_side_steps(self, t_start, k, h, instants, motions, height_m):
        """Step k of h from t_start (frame held), the motion at the instants inside it from side steps of
        its start."""
        x, t = self.x, self.t_s
        while instants and instants[0] < t_start + (k + 1) * h - 1e-9:
            instant = instants.pop(0)
            self.advance((instant - t_start) - k * h)
            motions.append((instant,) + self.imu_motion(height_m))
            self.x, self.t_s = x, t
        self.advance(h)

    def _electrical_transient(self, h):
        """The 4-state winding over one step of h with the wheel speed held: gives frame and wheel the
        torque impulse of the current's decaying difference from its settled value; returns that
        difference at the step's end [A]."""
        c = self.c
        tau_e = c.inductance_h / (c.resistance_ohm + self.series_ohm)
        difference = self.x[9] - self._settled_current_a(self.wheel_speed_rad_s)
        decay = math.exp(-h / tau_e)
        impulse = c.k_t_n_m_a * difference * tau_e * (1.0 - decay)  # [N m s]
        x = self.x
        p = x[1] if self.held else x[1] - impulse
        self.x = (x[0], p, x[2] + impulse / c.wheel_inertia_kg_m2) + x[3:]
        return difference * decay

    def _rk4_generic(self, h):
        f, x = self._derivatives, self.x
        h2, h6 = 0.5 * h, h / 6.0
        k1 = f(x)
        k2 = f(tuple(xi + h2 * ki for xi, ki in zip(x, k1)))
        k3 = f(tuple(xi + h2 * ki for xi, ki in zip(x, k2)))
        k4 = f(tuple(xi + h * ki for xi, ki in zip(x, k3)))
        return tuple(xi + h6 * (a + 2.0 * (b + cc) + d) for xi, a, b, cc, d in zip(x, k1, k2, k3, k4))

    def _rates_now(self):
        """(free_rates' constants q, rk4_free's motor constants) for the inputs held now; built once per
        change of the inputs (a loop period's pieces share them)."""
        push = self._push_torque_n_m if self.t_s < self.push_until_s else 0.0
        key = (self.steer_cmd_rad, self.series_ohm, self.source_v, push, self.drive_source_v,
               self.drive_series_ohm)
        if key == self._rates_key:
            return self._rates
        (tc, lim, mf, mls, c1, gk11, gk12, k2, k_t, r_w, ke, visc, stat, inv_ws, i2, inv_i2, trail, kpsi,
         kd, r_d, m_eff, a_f, inv_vs, inductance) = self._constants
        cmd, series, u = self.steer_cmd_rad, self.series_ohm, self.source_v
        kr = k_t / (r_w + series)
        per_ohm = 1.0 / (r_d + self.drive_series_ohm)
        a_u = kd * self.drive_source_v * per_ohm / m_eff
        a_v = kd * kd * per_ohm / m_eff
        self._rates_key = key
        self._rates = ((cmd, tc, lim, mls, mf, kr, u, ke, visc, stat, inv_ws, push, c1, gk11, gk12, k2,
                        inv_i2, a_u, a_v, a_f, inv_vs, trail, kpsi),
                       (u, ke, r_w + series, k_t, inductance / (r_w + series), i2))
        return self._rates

    def _rk4_fast(self, h, steps, ends=False):
        """rk4_free from the state now, with the inputs held now."""
        q, motor = self._rates_now()
        return rk4_free(q, motor, self.four_state, self.x, h, steps, ends)


# The numeric kernels of the riding plant's hot path: module-level functions on plain floats (the
# compiled build types them: tools/fast_pxd/sbmb/sim/riding_plant.pxd), which the plant calls.

def servo_rate(cmd_rad, steer_rad, time_constant_s, max_rate_rad_s):
    """The steering servo's rate [rad/s]: a first-order lag from steer_rad toward cmd_rad, limited to
    +-max_rate_rad_s (a NaN passes through)."""
    rate = (cmd_rad - steer_rad) / time_constant_s
    if rate > max_rate_rad_s:
        return max_rate_rad_s
    if rate < -max_rate_rad_s:
        return -max_rate_rad_s
    return rate


def free_rates(q, lean, p, w_abs, d, v, psi):
    """RidingPlant._derivatives' six coupled rates with the frame free: (lean' [rad/s], p' [N m],
    W' [rad/s^2], steer' [rad/s], v' [m/s^2], heading' [rad/s]) at lean [rad], lean momentum p
    [kg m^2/s], rotor's absolute rate W [rad/s], steer d [rad], speed v [m/s] and heading psi [rad];
    q: the constants of the inputs held (RidingPlant._rates_now)."""
    (cmd, tc, lim, mls, mf, kr, u, ke, visc, stat, inv_ws, push, c1, gk11, gk12, k2, inv_i2, a_u, a_v, a_f,
     inv_vs, trail, kpsi) = q
    sr = servo_rate(cmd, d, tc, lim)
    rate = (p - mls * sr) / mf
    w = w_abs - rate
    tau = kr * (u - ke * w) - visc * w
    if stat:
        tau -= stat * math.tanh(w * inv_ws)
    ts = math.tan(d)
    return (rate, push - tau - v * c1 * sr - gk11 * math.sin(lean) - gk12 * d - k2 * v * v * ts,
            tau * inv_i2, sr, a_u - a_v * v - a_f * math.tanh(v * inv_vs),
            (v * ts / math.cos(lean) + trail * sr) * kpsi)


def free_wheel_speed(q, p, w_abs, d):
    """The reaction wheel's speed relative to the frame [rad/s] at lean momentum p [kg m^2/s], rotor's
    absolute rate W [rad/s] and steer d [rad], the frame free; q as free_rates'."""
    cmd, tc, lim, mls, mf = q[0], q[1], q[2], q[3], q[4]
    return w_abs - (p - mls * servo_rate(cmd, d, tc, lim)) / mf


def rk4_free(q, motor, four_state, x, h, steps, ends):
    """`steps` RK4 steps of h [s] of free_rates from the plant's state x (RidingPlant's ten states), the
    inputs held (q as free_rates'); with the 4-state motor (four_state), each step starts with the
    winding's impulse (RidingPlant._electrical_transient) and ends with its current; motor: (source [V],
    k_e [V s], total resistance [ohm], k_t [N m/A], L / R [s], I2 [kg m^2]). Returns the new state; with
    `ends` (one step) also the first nine states after the impulse and their rates there and at the end."""
    sin, cos = math.sin, math.cos
    u, ke, r_total, k_t, tau_e, i2 = motor
    if four_state:
        decay = math.exp(-h / tau_e)
        undecayed = 1.0 - decay
    lean, p, w_abs, d, v, dist, north, east, psi, current = x
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(steps):
        if four_state:
            difference = current - (u - ke * free_wheel_speed(q, p, w_abs, d)) / r_total
            impulse = k_t * difference * tau_e * undecayed  # [N m s]
            p -= impulse
            w_abs += impulse / i2
        a1, b1, c1, d1, e1, f1 = free_rates(q, lean, p, w_abs, d, v, psi)
        v1, n1, s1 = v, v * cos(psi), v * sin(psi)
        if ends:
            start = (lean, p, w_abs, d, v, dist, north, east, psi)
            start_rates = (a1, b1, c1, d1, e1, v1, n1, s1, f1)
        v2, psi2 = v + h2 * e1, psi + h2 * f1
        a2, b2, c2, d2, e2, f2 = free_rates(q, lean + h2 * a1, p + h2 * b1, w_abs + h2 * c1, d + h2 * d1,
                                            v2, psi2)
        n2, s2 = v2 * cos(psi2), v2 * sin(psi2)
        v3, psi3 = v + h2 * e2, psi + h2 * f2
        a3, b3, c3, d3, e3, f3 = free_rates(q, lean + h2 * a2, p + h2 * b2, w_abs + h2 * c2, d + h2 * d2,
                                            v3, psi3)
        n3, s3 = v3 * cos(psi3), v3 * sin(psi3)
        v4, psi4 = v + h * e3, psi + h * f3
        a4, b4, c4, d4, e4, f4 = free_rates(q, lean + h * a3, p + h * b3, w_abs + h * c3, d + h * d3,
                                            v4, psi4)
        n4, s4 = v4 * cos(psi4), v4 * sin(psi4)
        lean += h6 * (a1 + 2.0 * (a2 + a3) + a4)
        p += h6 * (b1 + 2.0 * (b2 + b3) + b4)
        w_abs += h6 * (c1 + 2.0 * (c2 + c3) + c4)
        d += h6 * (d1 + 2.0 * (d2 + d3) + d4)
        v += h6 * (e1 + 2.0 * (e2 + e3) + e4)
        psi += h6 * (f1 + 2.0 * (f2 + f3) + f4)
        dist += h6 * (v1 + 2.0 * (v2 + v3) + v4)
        north += h6 * (n1 + 2.0 * (n2 + n3) + n4)
        east += h6 * (s1 + 2.0 * (s2 + s3) + s4)
        if four_state:
            current = (u - ke * free_wheel_speed(q, p, w_abs, d)) / r_total + difference * decay
    x = (lean, p, w_abs, d, v, dist, north, east, psi, current)
    if not ends:
        return x
    a, b, c, dd, e, f = free_rates(q, lean, p, w_abs, d, v, psi)
    return x, start, start_rates, (a, b, c, dd, e, v, v * cos(psi), v * sin(psi), f)


def motion(k, held, cmd, u, series, push, u_d, series_d, lean, p, w_abs, steer, v, psi, height_m):
    """The true IMU motion (RidingPlant.imu_motion): gyr [rad/s], specific force [m/s^2] (both body FRD,
    at an IMU height_m [m] above the rear contact point) and attitude quaternion body->NED, at lean [rad],
    lean momentum p [kg m^2/s], rotor's absolute rate W [rad/s], steer [rad], speed v [m/s] and heading
    psi [rad]; held: the frame held by hand; the inputs: steer command cmd [rad], the wheel motor's source
    u [V] and series_ohm, the push [N m], the drive's source u_d [V] and series_d [ohm]; k: the bike's
    constants (RidingPlant._motion_constants). The terms of steer_rate_rad_s, lean_rate_rad_s,
    _lean_momentum_rate and the drive's acceleration, in their order."""
    sin, cos, tanh = math.sin, math.cos, math.tanh
    (tc, lim, mf, mls, c1, gk11, gk12, k2, k_t, r_w, ke, visc, stat, trail, kpsi, k_v_s, radius, r_d,
     resist_n, m_eff, g) = k
    steer_rate = servo_rate(cmd, steer, tc, lim)
    cl, sl = cos(lean), sin(lean)
    tan_steer = math.tan(steer)
    psi_rate = (v * tan_steer / cl + trail * steer_rate) * kpsi
    # lean'' from p' = Mf lean'' + M_ls steer''; steer'' of the lag (0 while the rate limit holds)
    steer_acc = 0.0 if abs(steer_rate) >= lim else -steer_rate / tc
    if held:
        rate = lean_acc = v_dot = 0.0
    else:
        rate = (p - mls * steer_rate) / mf
        w = w_abs - rate
        tau = k_t * ((u - ke * w) / (r_w + series)) - visc * w
        if stat:
            tau -= stat * tanh(w / W_STICTION_RAD_S)
        dp = push - tau - v * c1 * steer_rate - gk11 * sl - gk12 * steer - k2 * v * v * tan_steer
        lean_acc = (dp - mls * steer_acc) / mf
        traction = k_v_s * ((u_d - k_v_s * v / radius) / (r_d + series_d)) / radius
        v_dot = (traction - resist_n * tanh(v / V_STICTION_M_S)) / m_eff
    cs = cos(steer)
    psi_acc = kpsi * (v_dot * tan_steer / cl + v * steer_rate / (cs ** 2 * cl)
                      + v * tan_steer * sl * rate / (cl * cl) + trail * steer_acc)
    wx, wy, wz = rate, psi_rate * sl, psi_rate * cl
    ax, ay = lean_acc, psi_acc * sl + psi_rate * cl * rate
    h = height_m
    lateral = v * psi_rate  # the rear contact point's centripetal acceleration
    acc = (v_dot - h * (ay + wx * wz),
           cl * lateral + h * (ax - wy * wz) - sl * g,
           -sl * lateral + h * (wx * wx + wy * wy) - cl * g)
    ch, sh, cr, sr = cos(0.5 * psi), sin(0.5 * psi), cos(0.5 * lean), sin(0.5 * lean)
    return (wx, wy, wz), acc, (ch * cr, ch * sr, sh * sr, sh * cr)


def hermite_motions(k, inputs, push_until, x0, f0, x1, f1, t0, h, before, instants, height_m, motions):
    """The IMU motions (motion(), the frame free) at the instants [s] at the front of the sorted list
    `instants` that come before `before` [s], popped from it and appended to `motions` as (t, gyr, acc,
    q): the state at each is the cubic Hermite interpolant of an RK4 step of h [s] from t0 [s], from the
    states x0 to x1 (RidingPlant's first nine states, at least) with the rates f0 and f1 there (as rk4_free's
    `ends`); inputs: motion's (cmd, u, series, push, u_d, series_d), the push until push_until [s]."""
    cmd, u, series, push, u_d, series_d = inputs
    l0, p0, w0, d0, v0, _, _, _, psi0 = x0
    dl0, dp0, dw0, dd0, dv0, _, _, _, dpsi0 = f0
    l1, p1, w1, d1, v1, _, _, _, psi1 = x1[:9]
    dl1, dp1, dw1, dd1, dv1, _, _, _, dpsi1 = f1
    while instants and instants[0] < before:
        t = instants.pop(0)
        s = (t - t0) / h
        s2 = s * s
        s3 = s2 * s
        a0, a1 = 2.0 * s3 - 3.0 * s2 + 1.0, 3.0 * s2 - 2.0 * s3
        b0, b1 = h * (s3 - 2.0 * s2 + s), h * (s3 - s2)
        motions.append((t,) + motion(
            k, False, cmd, u, series, push if t < push_until else 0.0, u_d, series_d,
            a0 * l0 + b0 * dl0 + a1 * l1 + b1 * dl1, a0 * p0 + b0 * dp0 + a1 * p1 + b1 * dp1,
            a0 * w0 + b0 * dw0 + a1 * w1 + b1 * dw1, a0 * d0 + b0 * dd0 + a1 * d1 + b1 * dd1,
            a0 * v0 + b0 * dv0 + a1 * v1 + b1 * dv1, a0 * psi0 + b0 * dpsi0 + a1 * psi1 + b1 * dpsi1,
            height_m))

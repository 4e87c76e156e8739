"""Is the forward speed estimate plausible? The gyro's yaw rate against the one the steer and the
estimated speed make (MicroPython-safe): a check the bike can make without a wheel sensor.

A bike that rolls without slip turns at psi' = (v tan(steer) + c steer' cos(lean)) cos(lambda) / (w cos(lean))
(w wheelbase, c trail, lambda the steer axis's tilt; sbmb.sim.riding_plant), so the body's yaw rate is
    r = psi' cos(lean) = v kappa + c steer' cos(lean) cos(lambda) / w,    kappa = tan(steer) cos(lambda) / w.
Over a window (exponential, WINDOW_S) the check fits the speed the gyro says, v_gyro = sum(kappa (r - trail
term)) / sum(kappa^2), beside the model's over the same weights, once the bars have steered enough to
tell (the steer of at least MIN_STEER_DEG held over the window, or more for less time); the steer is
the servo's lag behind its commands (sbmb.control.steer_servo). They disagree grossly when
|v_gyro - v_model| > max(ABS_TOLERANCE_M_S, tolerance |v_model|) ([ride] speed_check_tolerance), and the speed
is implausible once that has lasted HOLD_S: a stall, a carpet, a slope, a drive that gives more or less than
its model. Riding straight the gyro cannot tell; riding-lqr's own balancing steers enough at speed.
"""

import math

from sbmb.control.steer_servo import SteerServo

WINDOW_S = 0.5
MIN_STEER_DEG = 2.0
ABS_TOLERANCE_M_S = 0.25
HOLD_S = 0.2


class YawSpeedCheck:
    """`update(...)` each period; True once the speed estimate is implausible. `gyro_speed_m_s`,
    `model_speed_m_s`: the window's fits (None: too little steer to tell)."""

    def __init__(self, params):
        gm = params.geometry
        self.servo = SteerServo(params)
        self.tolerance = params.ride.speed_check_tolerance
        self._per_tan = math.cos(gm.steer_axis_tilt_rad) / gm.wheelbase_m  # kappa per tan(steer) [1/m]
        self._trail_m = gm.trail_m
        self._min_weight = 0.5 * (math.tan(math.radians(MIN_STEER_DEG)) * self._per_tan) ** 2 * WINDOW_S
        self.reset()

    def reset(self):
        self.steer_rad = 0.0  # where the bars are, by the servo's lag
        self._command_rad = 0.0
        self._kk = self._ky = self._kv = 0.0
        self._disagree_s = 0.0
        self.gyro_speed_m_s = self.model_speed_m_s = None

    def update(self, speed_m_s, yaw_rate_rad_s, lean_rad, steer_command_rad, dt_s):
        """The model's speed [m/s], the gyro's body yaw rate [rad/s] and the lean [rad] measured now,
        the servo command sent now [rad]; True while implausible for HOLD_S."""
        servo = self.servo
        steer_rate = servo.rate_rad_s(self.steer_rad, self._command_rad)
        kappa = math.tan(self.steer_rad) * self._per_tan
        r = yaw_rate_rad_s - self._trail_m * steer_rate * math.cos(lean_rad) * self._per_tan
        decay = math.exp(-dt_s / WINDOW_S)
        self._kk = self._kk * decay + kappa * kappa * dt_s
        self._ky = self._ky * decay + kappa * r * dt_s
        self._kv = self._kv * decay + kappa * kappa * speed_m_s * dt_s
        self._command_rad = servo.clamp(steer_command_rad)  # what the bars follow over the coming period
        self.steer_rad = servo.follow(self.steer_rad, self._command_rad, dt_s)
        if self._kk < self._min_weight:
            self.gyro_speed_m_s = self.model_speed_m_s = None
            self._disagree_s = 0.0
            return False
        self.gyro_speed_m_s, self.model_speed_m_s = self._ky / self._kk, self._kv / self._kk
        error = abs(self.gyro_speed_m_s - self.model_speed_m_s)
        if error > max(ABS_TOLERANCE_M_S, self.tolerance * abs(self.model_speed_m_s)):
            self._disagree_s += dt_s
        else:
            self._disagree_s = 0.0
        return self._disagree_s >= HOLD_S

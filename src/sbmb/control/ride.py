"""The rider's commands to the drive motor and the steering servo, and the forward speed: one path for
`sbmb run` on every board and for `sbmb ride` (MicroPython-safe). Settings: the bike's [ride] section.

`BalanceLoop(..., ride=RideControl(...))` calls it twice a period:
- `before(setpoint, dt_s)`, ahead of the estimator: polls the RC app (`board.commands`, sbmb.hal.bluetooth)
  into the setpoint (its text lines go to `on_line(text)` when set): speed = the app's fraction of
  `top_speed_m_s`, ramped at `accel_m_s2`; steer = the app's servo angle through the linkage (rad, + = right),
  slewing at most `steer_rate_deg_s`. Returns the forward speed estimate (sbmb.control.speed_estimate: the
  drive model through its believed driver, corrected by
  `board.speed_sensor` when fitted), which the loop hands to the estimator and the controller.
- `check_speed(yaw_rate, lean, dt_s)`, after `after` while armed: the gyro's yaw rate against the one the
  steer and the speed estimate make (sbmb.control.speed_check); the loop turns its warning into the
  supervisor's failsafe speed_implausible.
- `after(armed, steer_cmd_rad)`: while armed, the drive gets the [drive] model's voltage for the
  commanded speed and its ramp (with the resisting force the speed estimate learned from the wheel
  sensor) plus a PI correction on (commanded - estimated speed), as the PWM its believed driver turns
  into that voltage's current (sbmb.control.driver_model), within the board's `max_drive_pwm` (off once
  the command has come down to a stop); the servo gets the controller's steer
  when it steers (riding-lqr: the rider's steer is then its turn command), else the rider's. Not armed: drive
  off, commands back to 0, bars straight.
RC link lost (the protocol's timeout): the protocol stops the drive and centres the steer, so the speed
command ramps to 0 and the bars go back to straight at the rider's pace, while the reaction wheel keeps
balancing.
"""

import math

from sbmb.control.drive import DriveConstants
from sbmb.control.driver_model import drive_driver_model
from sbmb.control.speed_check import YawSpeedCheck
from sbmb.control.speed_estimate import SpeedEstimator
from sbmb.control.steer_servo import SteerServo


def _toward(value, target, step):
    return target if abs(target - value) <= step else value + (step if target > value else -step)


class RideControl:
    """Drive and steering from the rider's commands. `voltage_max_v`, `pwm_max`: the PWM scale."""

    def __init__(self, board, params, voltage_max_v, pwm_max):
        r = params.ride
        self.board = board
        self.drive = DriveConstants(params)
        self.servo = SteerServo(params, board.steer_servo)  # the board's trim is where the bars are straight
        self.driver = drive_driver_model(params, self.drive)
        self.speed = SpeedEstimator(self.drive, self.driver, getattr(board, "speed_sensor", None))
        # a board whose drive moves nothing (the simulated standing plant) has no speed to check
        self.speed_check = YawSpeedCheck(params) if getattr(board, "has_drive", True) else None
        self.top_speed_m_s = r.top_speed_m_s
        self.accel_m_s2 = r.accel_m_s2
        self.steer_rate_rad_s = math.radians(r.steer_rate_deg_s)
        self.kp_v_s_m = r.speed_gain_v_s_m
        self.ki_v_m = r.speed_integral_gain_v_m
        self.voltage_max_v = voltage_max_v
        self.pwm_max = pwm_max
        self.max_drive_pwm = min(pwm_max, getattr(board, "max_drive_pwm", pwm_max))
        self.target_speed_m_s = 0.0  # the rider's commands before the ramp and the slew
        self.target_steer_rad = 0.0
        self.drive_pwm = 0
        self.drive_voltage_v = 0.0  # what drive_pwm stands for
        self.servo_command_rad = 0.0  # the steer sent to the servo this period
        self._setpoint = None
        self._accel_m_s2 = 0.0  # the speed command's ramp this period
        self._integral_v = 0.0  # the PI correction's integral part [V]
        self._dt_s = 0.0
        self.events = []  # the RC app's events polled this period (the supervisor takes arm and link)
        self.on_line = None  # called with each text line from the RC link (sbmb.live.line_commands)

    def before(self, setpoint, dt_s):
        """The rider's commands into setpoint; returns the forward speed estimate [m/s]."""
        commands = self.board.commands
        if commands is not None:
            self.events = commands.poll()
            for kind, value in self.events:
                if kind == "line" and self.on_line is not None:
                    self.on_line(value)
            rc = commands.protocol
            self.target_speed_m_s = rc.drive_fraction() * self.top_speed_m_s
            self.target_steer_rad = self.servo.steer_rad(rc.steer_deg)
        previous = setpoint.speed_m_s
        setpoint.speed_m_s = _toward(previous, self.target_speed_m_s, self.accel_m_s2 * dt_s)
        self._accel_m_s2 = (setpoint.speed_m_s - previous) / dt_s if dt_s > 0.0 else 0.0
        setpoint.steer_rad = _toward(setpoint.steer_rad, self.target_steer_rad, self.steer_rate_rad_s * dt_s)
        self._setpoint, self._dt_s = setpoint, dt_s
        return self.speed.update(self.drive_voltage_v, dt_s)

    def after(self, armed, steer_cmd_rad):
        """Drive and servo outputs for this period."""
        board, sp = self.board, self._setpoint
        if not armed or sp is None:
            self.stop()
            if sp is not None:
                sp.speed_m_s = sp.steer_rad = 0.0
            return
        if sp.speed_m_s == 0.0 and self.target_speed_m_s == 0.0:
            self._integral_v = 0.0  # stopped and asked to stay: the drive rests, whatever the estimate says
            self._set_drive(0)
        else:
            error = sp.speed_m_s - self.speed.speed_m_s
            limit = self.voltage_max_v
            self._integral_v = max(-limit, min(limit, self._integral_v + self.ki_v_m * error * self._dt_s))
            feedforward = self.drive.voltage_v(sp.speed_m_s, self._accel_m_s2, self.speed.resist_n)
            voltage = feedforward + self.kp_v_s_m * error + self._integral_v
            command = self.driver.command_v(voltage, self.speed.speed_m_s)
            self._set_drive(int(round(command / self.voltage_max_v * self.pwm_max)))
        if board.steer_servo is not None:
            steer = steer_cmd_rad if steer_cmd_rad is not None else sp.steer_rad
            board.steer_servo.set_angle_deg(self.servo.servo_deg(steer))
            self.servo_command_rad = steer

    def check_speed(self, yaw_rate_rad_s, lean_rad, dt_s):
        """After `after`: the yaw-rate check of the speed estimate over this period (the body's yaw rate
        and lean measured now); "" or the warning while the gyro disagrees with the estimate."""
        check = self.speed_check
        if (check is None or not check.update(self.speed.speed_m_s, yaw_rate_rad_s, lean_rad,
                                              self.servo_command_rad, dt_s)):
            return ""
        return "speed estimate implausible: gyro says %.2f m/s, model %.2f m/s" % (check.gyro_speed_m_s,
                                                                                   check.model_speed_m_s)

    def stop(self):
        """Drive off, bars straight."""
        self._integral_v = 0.0
        self._set_drive(0)
        if self.speed_check is not None:
            self.speed_check.reset()
        if self.board.steer_servo is not None:
            self.board.steer_servo.set_angle_deg(self.servo.centre_deg)
            self.servo_command_rad = 0.0

    def _set_drive(self, pwm):
        pwm = max(-self.max_drive_pwm, min(self.max_drive_pwm, pwm))
        if self.board.drive_motor is None:
            pwm = 0
        elif pwm:
            self.board.drive_motor.set_pwm(pwm)
        else:
            self.board.drive_motor.stop()
        self.drive_pwm = pwm
        self.drive_voltage_v = pwm * self.voltage_max_v / self.pwm_max

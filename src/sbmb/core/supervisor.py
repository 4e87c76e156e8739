"""Safety supervisor: arms when nearly upright after calibration, cuts the motor on a fall or a fault,
and says why it stopped (MicroPython-safe)."""

import math

CALIBRATING = "calibrating"
DISARMED = "disarmed"
ARMED = "armed"
STOPPED = "stopped"


class Supervisor:
    def __init__(self, arm_max_lean_rad, fall_lean_rad):
        if not 0.0 < arm_max_lean_rad < fall_lean_rad:
            raise ValueError("need 0 < arm lean < fall lean, got %r, %r rad" % (arm_max_lean_rad, fall_lean_rad))
        self.arm_max_lean_rad = arm_max_lean_rad
        self.fall_lean_rad = fall_lean_rad
        self.state = CALIBRATING
        self.reason = ""
        self.armed_at_s = None

    @property
    def motor_enabled(self):
        return self.state == ARMED

    def update(self, t_s, lean_rad, calibrated):
        """Advances the state machine; returns True while the motor may run."""
        if self.state == CALIBRATING and calibrated:
            self.state = DISARMED
        if self.state == DISARMED and abs(lean_rad) <= self.arm_max_lean_rad:
            self.state = ARMED
            self.armed_at_s = t_s
        elif self.state == ARMED and abs(lean_rad) > self.fall_lean_rad:
            self.stop(
                "fell: lean %.1f deg beyond the %.1f deg limit at t = %.2f s"
                % (math.degrees(lean_rad), math.degrees(self.fall_lean_rad), t_s)
            )
        return self.state == ARMED

    def stop(self, reason):
        """Stops for good (fault, fall, end of run); the first reason is kept."""
        if self.state != STOPPED:
            self.state = STOPPED
            self.reason = reason

"""One channel of an L293D H-bridge: EN (PWM) and the two direction inputs IN1, IN2.

Forward: IN1 high, IN2 low, EN at duty |pwm| / 255. Reverse: IN1 low, IN2 high. Coast (`stop()`):
EN low, both outputs float. Brake (`brake()`): EN high, IN1 = IN2 = low, the motor terminals shorted.
On a change of direction both half-bridges are switched off for `dead_time_us` first.

`enable`, `in1`, `in2` are output devices with a writable `value` (gpiozero's PWMOutputDevice and
DigitalOutputDevice, or any object shaped so); `clock` gives `now_us` / `sleep_until_us`.
MicroPython-safe.
"""

PWM_FULL = 255


class L293DChannel:
    def __init__(self, enable, in1, in2, clock, dead_time_us=500, reverse=False):
        self.enable = enable
        self.in1 = in1
        self.in2 = in2
        self.clock = clock
        self.dead_time_us = dead_time_us
        self.reverse = reverse
        self.pwm = 0
        self._direction = 0  # +1 forward, -1 reverse, 0 coasting, 2 braking
        self.stop()

    def set_pwm(self, pwm):
        """Signed duty -255 ... 255 (clamped); 0 coasts."""
        pwm = int(max(-PWM_FULL, min(PWM_FULL, pwm)))
        if pwm == 0:
            self.stop()
            return
        direction = 1 if pwm > 0 else -1
        if direction != self._direction:
            if self._direction != 0:
                self._off_for_dead_time()
            forward = (direction > 0) != self.reverse
            self.in1.value = 1 if forward else 0
            self.in2.value = 0 if forward else 1
            self._direction = direction
        self.enable.value = abs(pwm) / PWM_FULL
        self.pwm = pwm

    def stop(self):
        """Coast: both outputs off (high impedance)."""
        self.enable.value = 0
        self.in1.value = 0
        self.in2.value = 0
        self._direction = 0
        self.pwm = 0

    def brake(self):
        """Short the motor through the low-side switches."""
        if self._direction in (1, -1):
            self._off_for_dead_time()
        self.in1.value = 0
        self.in2.value = 0
        self.enable.value = 1
        self._direction = 2
        self.pwm = 0

    def _off_for_dead_time(self):
        self.enable.value = 0
        self.in1.value = 0
        self.in2.value = 0
        self.clock.sleep_until_us(self.clock.now_us() + self.dead_time_us)

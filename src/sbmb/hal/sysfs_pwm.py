"""Hardware PWM through the Linux sysfs interface: /sys/class/pwm/pwmchipN/pwmM.

gpiozero's lgpio backend times PWM in software, which makes a servo jitter; the Pi's PWM block does not.
With `dtoverlay=pwm-2chan,pin=12,func=4,pin2=13,func2=4` in config.txt (tools/install-pi.sh) GPIO12 is
channel 0 and GPIO13 channel 1 of pwmchip0. The object has the shape the drivers use: a writable duty
`value` (0 ... 1) and `close()`.
"""

import os
import time

from sbmb.errors import ConfigError

SYSFS_PWM = "/sys/class/pwm"
EXPORT_WAIT_S = 1.0  # udev needs a moment to hand the new channel's files to the gpio group


class SysfsPWM:
    def __init__(self, chip, channel, frequency_hz, root=SYSFS_PWM):
        self.chip_dir = os.path.join(root, "pwmchip%d" % chip)
        self.channel = channel
        self.dir = os.path.join(self.chip_dir, "pwm%d" % channel)
        if not os.path.isdir(self.chip_dir):
            raise ConfigError("hardware PWM: %s does not exist; add "
                              "dtoverlay=pwm-2chan,pin=12,func=4,pin2=13,func2=4 to config.txt "
                              "(tools/install-pi.sh) or set hardware_pwm = false" % self.chip_dir)
        self._exported = False
        if not os.path.isdir(self.dir):
            self._write(os.path.join(self.chip_dir, "export"), channel)
            self._exported = True
            self._wait_for_channel()
        self.period_ns = int(round(1e9 / frequency_hz))
        self._write(os.path.join(self.dir, "duty_cycle"), 0)  # a duty above the new period is refused
        self._write(os.path.join(self.dir, "period"), self.period_ns)
        self._write(os.path.join(self.dir, "enable"), 1)
        self._duty_path = os.path.join(self.dir, "duty_cycle")
        self._value = 0.0
        self._open = True

    @property
    def value(self):
        return self._value

    @value.setter
    def value(self, duty):
        duty = min(1.0, max(0.0, duty))
        self._write(self._duty_path, int(round(duty * self.period_ns)))
        self._value = duty

    def close(self):
        if not self._open:
            return
        self.value = 0.0
        self._open = False
        self._write(os.path.join(self.dir, "enable"), 0)
        if self._exported:
            self._write(os.path.join(self.chip_dir, "unexport"), self.channel)

    def _wait_for_channel(self):
        deadline = time.monotonic() + EXPORT_WAIT_S
        while not os.access(os.path.join(self.dir, "enable"), os.W_OK):
            if time.monotonic() > deadline:
                raise ConfigError("hardware PWM: %s did not appear (or is not writable: join the gpio group)"
                                  % self.dir)
            time.sleep(0.01)

    @staticmethod
    def _write(path, number):
        try:
            with open(path, "w") as f:
                f.write("%d\n" % number)
        except OSError as exc:
            raise ConfigError("hardware PWM: cannot write %s (%s)" % (path, exc.strerror))

"""A directory laid out like /sys/class/pwm with pwmchip0 and its channels 0 and 1 already exported."""

import os


def make_pwm_root(tmp_path, channels=(0, 1)):
    chip = tmp_path / "pwm" / "pwmchip0"
    chip.mkdir(parents=True)
    for name in ("export", "unexport"):
        (chip / name).write_text("")
    for channel in channels:
        d = chip / ("pwm%d" % channel)
        d.mkdir()
        for name in ("period", "duty_cycle", "enable"):
            (d / name).write_text("0\n")
    return str(tmp_path / "pwm")


def read_channel(root, channel):
    """(period [ns], duty [ns], enabled) as the kernel would see them."""
    d = os.path.join(root, "pwmchip0", "pwm%d" % channel)
    return tuple(int(open(os.path.join(d, name)).read()) for name in ("period", "duty_cycle", "enable"))


def duty(root, channel):
    period, on, _ = read_channel(root, channel)
    return on / period

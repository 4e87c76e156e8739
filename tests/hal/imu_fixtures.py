"""Shared pieces for the IMU tests: a virtual clock, a constant sample source, the emulated chip."""

import random

from sbmb.core.clock import VirtualClock
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

# Chip-frame values (distinct per axis so a swapped or mis-signed axis shows).
GYR_CHIP = (0.5, -1.25, 2.0)  # rad/s
ACC_CHIP = (1.5, -2.5, 9.0)  # m/s^2
MAG_AK = (20.0, -35.0, 42.0)  # uT, AK8963 axes
# A few LSB of white noise per sample (a real chip has more): every sample differs, as on a real
# chip (a frozen output is a fault the driver detects).
GYR_NOISE = 0.001  # rad/s (4 LSB at +-500 deg/s)
ACC_NOISE = 0.005  # m/s^2 (4 LSB at +-4 g)


def constant_source(gyr=GYR_CHIP, acc=ACC_CHIP, mag=MAG_AK, noise=True, seed=1):
    """The same motion at every instant; with sensor noise unless noise=False (then the driver must
    run with stuck_samples=0: a noiseless chip repeats itself)."""
    rng = random.Random(seed)
    kg, ka = (GYR_NOISE, ACC_NOISE) if noise else (0.0, 0.0)

    def source(t_s):
        if not noise:
            return gyr, acc, mag
        return (tuple(g + kg * rng.gauss(0.0, 1.0) for g in gyr),
                tuple(a + ka * rng.gauss(0.0, 1.0) for a in acc), mag)
    return source


def emulated(source=None, **kw):
    clock = VirtualClock()
    chip = EmulatedMPU9250(clock, source or constant_source(), **kw)
    return clock, chip


def read_every(driver, clock, n, dt_us=10000):
    samples = []
    for _ in range(n):
        clock.advance_us(dt_us)
        samples.append(driver.read())
    return samples

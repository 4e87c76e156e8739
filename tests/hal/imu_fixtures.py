"""Shared pieces for the IMU tests: a virtual clock, a constant sample source, the emulated chip."""

from sbmb.core.clock import VirtualClock
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

# Chip-frame values (distinct per axis so a swapped or mis-signed axis shows).
GYR_CHIP = (0.5, -1.25, 2.0)  # rad/s
ACC_CHIP = (1.5, -2.5, 9.0)  # m/s^2
MAG_AK = (20.0, -35.0, 42.0)  # uT, AK8963 axes


def constant_source(gyr=GYR_CHIP, acc=ACC_CHIP, mag=MAG_AK):
    def source(t_s):
        return gyr, acc, mag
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

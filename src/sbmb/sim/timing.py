"""Time as it passes in one step of the simulated board's loop ([timing] section, pure Python).

A step on the Pi reads the IMU over I2C, computes, and writes the PWM. In simulation the virtual clock
advances through each part at the point it happens (the plant moves on meanwhile), so the PWM acts
later than the samples it came from, and a step that takes longer than the loop period is an overrun.

- The chip's samples: at its output data rate, half a period off the loop's ticks (its clock is its own),
  each the truth of its DLPF group delay earlier (the register map's, gyro and accelerometer differ;
  sbmb.sim.emulated_mpu9250's table). sbmb.hal.mpu9250 reads as imu_read says: "fifo", the mean of the
  samples that arrived since its last read; "newest", the output registers' newest sample, read after
  the AK8963 so that only the later transfers stand between it and the PWM (imu_sample_rate_hz = 0:
  the read gets the truth of its own instant).
- IMU read: the driver's transfers ("fifo": FIFO count, the FIFO's 14-byte samples, the AK8963's
  ST1..ST2, the full-scale pair, one register of its table check; "newest": INT_STATUS, the AK8963, the 14
  output bytes, the full-scale pair, one checked register), each START, address+W, register, repeated START,
  address+R, the data bytes, STOP, 9 clocks per byte, plus the kernel's overhead.
- Noise: what one read returns carries the sensor's noise density over its noise band: the DLPF's
  (a first-order low-pass's pi/2 times its bandwidth) or Nyquist of the samples, whichever is narrower,
  divided among the samples a read averages.
- Compute: the step's computation between the read and the PWM write.
- Bridge (bridge_baud > 0): the Nano reads the chip and sends an IMU frame, the Pi sends SET_OUTPUTS
  back; each frame takes 10 bits per byte on the wire. The Pi then does no I2C itself.
- actuation_delay_us: any further delay between the PWM write and the pins.
"""

import math

from sbmb.hal.bridge.protocol import CRC_LEN, HEADER_LEN, IMU, SET_OUTPUTS, payload_length
from sbmb.hal.mpu9250 import DLPF_CODE
from sbmb.sim.emulated_mpu9250 import ACCEL_DLPF, GYRO_DLPF

FIRST_ORDER_NOISE_BAND = math.pi / 2  # a first-order low-pass's noise bandwidth per Hz of bandwidth

FIFO_SAMPLE_BYTES = 14  # accel, temperature, gyro
READ_TRANSFER_BYTES = (2, 8, 2, 1)  # FIFO count, AK8963 ST1..ST2, full-scale pair, one checked register
BEFORE_SAMPLE_BYTES = (1, 8)  # INT_STATUS, AK8963 ST1..ST2: "newest" reads them before the sample
AFTER_SAMPLE_BYTES = (2, 1)  # full-scale pair, one checked register: after the sample in either read
BITS_PER_SERIAL_BYTE = 10  # start, 8 data, stop


def i2c_read_us(data_bytes, clock_hz, overhead_us):
    """Time [us] of one register read of data_bytes on an I2C bus at clock_hz (0: instantaneous)."""
    if clock_hz <= 0.0:
        return 0.0
    bits = 1 + 9 + 9 + 1 + 9 + 9 * data_bytes + 1  # START addr+W reg rSTART addr+R data STOP
    return bits * 1e6 / clock_hz + overhead_us


def serial_frame_us(payload_bytes, baud):
    """Time [us] of one bridge frame with payload_bytes on a serial link at baud."""
    return (HEADER_LEN + payload_bytes + CRC_LEN) * BITS_PER_SERIAL_BYTE * 1e6 / baud


class Timing:
    """What each part of a step costs in time, from a configuration's [timing] section.

    gyro_delay_s / accel_delay_s (how old the truth in a sample is when the chip takes it, plus the
    bridge's transfer), sample_period_s (the chip's output data rate; 0: none), compute_us,
    actuation_delay_s (from the PWM write to the pins' new command); `imu_read_us(n)`: the Pi's time
    reading n FIFO samples, `before_sample_us` of it before the sample is taken ("newest").
    `dense_samples` (default True): the simulated board takes the truth at each sample's instant by
    dense output (a side step of the plant from the step that contains it); False: it splits the
    plant's integration there (the gyro's instants; the accelerometer's interpolated).
    """

    dense_samples = True

    def __init__(self, params):
        t = params.timing
        self.compute_us = t.compute_us
        self.sample_period_s = 1.0 / t.imu_sample_rate_hz if t.imu_sample_rate_hz else 0.0
        self.newest = t.imu_read == "newest"
        code = DLPF_CODE.get(t.imu_dlpf_hz) if t.imu_dlpf_hz else None
        gyro_delay = GYRO_DLPF[code][1] if code is not None else 0.0
        accel_delay = ACCEL_DLPF[code][1] if code is not None else 0.0
        self.gyro_band_hz = GYRO_DLPF[code][0] if code is not None else None
        self.accel_band_hz = ACCEL_DLPF[code][0] if code is not None else None
        self._clock_hz, self._overhead_us = t.i2c_clock_hz, t.i2c_overhead_us
        self.actuation_delay_s = t.actuation_delay_us * 1e-6
        self._pi_reads = not t.bridge_baud
        if t.bridge_baud:
            # The Nano reads the chip (as the Pi would), then the frame travels; the Pi takes it from its
            # buffer.
            transfer_s = ((self._bus_us(max(1, self.samples_per_read(params)))
                           + serial_frame_us(payload_length(IMU), t.bridge_baud)) * 1e-6)
            gyro_delay += transfer_s
            accel_delay += transfer_s
            self.actuation_delay_s += serial_frame_us(payload_length(SET_OUTPUTS), t.bridge_baud) * 1e-6
        self.gyro_delay_s = gyro_delay
        self.accel_delay_s = accel_delay
        self._before_us, self._read_us = None, {}  # the bus times, made once (the same every read)

    def samples_per_read(self, params):
        """Samples a read at the loop rate averages (1 without a sample rate or for "newest")."""
        if not self.sample_period_s or self.newest:
            return 1
        return max(1, int(round(1.0 / (params.loop.rate_hz * self.sample_period_s))))

    def _bus_us(self, n_samples):
        if self.newest:
            transfers = BEFORE_SAMPLE_BYTES + (FIFO_SAMPLE_BYTES,) + AFTER_SAMPLE_BYTES
        else:
            transfers = (FIFO_SAMPLE_BYTES * n_samples,) + READ_TRANSFER_BYTES
        return sum(i2c_read_us(n, self._clock_hz, self._overhead_us) for n in transfers)

    def before_sample_us(self):
        """The Pi's read before its sample is taken: "newest" reads INT_STATUS and the AK8963 first."""
        if self._before_us is None:
            self._before_us = 0.0 if not (self.newest and self._pi_reads) else sum(
                i2c_read_us(n, self._clock_hz, self._overhead_us) for n in BEFORE_SAMPLE_BYTES)
        return self._before_us

    def noise_bands_hz(self, params):
        """(gyro, accel) noise bandwidth [Hz] of one read: the DLPF's or the samples' Nyquist, whichever
        is narrower, shared among the samples it averages (no sample rate: the loop's Nyquist)."""
        if not self.sample_period_s:
            return params.loop.rate_hz / 2.0, params.loop.rate_hz / 2.0
        nyquist, n = 0.5 / self.sample_period_s, self.samples_per_read(params)
        return tuple((nyquist if band is None else min(FIRST_ORDER_NOISE_BAND * band, nyquist)) / n
                     for band in (self.gyro_band_hz, self.accel_band_hz))

    def imu_read_us(self, n_samples):
        """The Pi's time [us] reading n FIFO samples and the rest of a read (0 through the bridge)."""
        us = self._read_us.get(n_samples)
        if us is None:
            us = self._read_us[n_samples] = self._bus_us(n_samples) if self._pi_reads else 0.0
        return us

    def keeps_history(self):
        """True when a sample reports the past (the board must remember the motion)."""
        return self.gyro_delay_s > 0.0 or self.accel_delay_s > 0.0 or self.sample_period_s > 0.0

    def sample_times_s(self, t_prev_read_s, t_read_s):
        """The chip's sample instants a read at t_read_s averages: those after the previous read (at
        t_prev_read_s; None: only the latest), at least the latest; they fall at (k + 1/2) sample periods.
        Without a sample rate: the read's own instant."""
        p = self.sample_period_s
        if p == 0.0:
            return [t_read_s]
        last = math.floor(t_read_s / p - 0.5 + 1e-9)
        first = (last if t_prev_read_s is None
                 or self.newest else max(math.floor(t_prev_read_s / p - 0.5 + 1e-9) + 1, last - 40))
        return [(k + 0.5) * p for k in range(min(first, last), last + 1)]

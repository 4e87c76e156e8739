"""Time as it passes in a simulated step: the bus, the chip's filter and samples, the computation, the
link; the virtual clock moves through them, so latency and overruns mean something."""

import pytest

from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.emulated_imu import use_emulated_imu
from sbmb.sim.hardware import ideal_actuator, ideal_hardware
from sbmb.sim.scenario import Scenario, simulate
from sbmb.sim.timing import Timing, i2c_read_us


@pytest.fixture(scope="module")
def params():
    return load_params()


def test_i2c_read_time_is_the_bytes_at_the_clock():
    # START, address+W, register, repeated START, address+R, 14 data bytes, STOP: 156 clocks.
    assert i2c_read_us(14, 400e3, 0.0) == pytest.approx(156 / 0.4)
    assert i2c_read_us(14, 100e3, 30.0) == pytest.approx(1560 + 30)
    assert i2c_read_us(14, 0.0, 30.0) == 0.0


FIFO_READ = {"timing__imu_read": "fifo", "timing__imu_dlpf_hz": 184, "timing__imu_sample_rate_hz": 200.0}


def driver_transfers(params):
    """The data bytes of each transfer of one sbmb.hal.mpu9250 read 10 ms after the last, over the emulated
    chip set up as params' [timing] says."""
    board = SimBoard(params.replace(timing__i2c_clock_hz=0.0, timing__compute_us=0.0), ideal_sensors=True)
    use_emulated_imu(board)
    imu, sizes = board.imu, []
    bus = imu.device.bus

    class Spy:
        def readfrom_mem_into(self, address, reg, buf):
            sizes.append(len(buf))
            return bus.readfrom_mem_into(address, reg, buf)

        def writeto_mem(self, address, reg, buf):
            sizes.append(len(buf))
            return bus.writeto_mem(address, reg, buf)

    imu.device.bus = imu.magnetometer.device.bus = Spy()
    board.clock.advance_us(10000)
    imu.read()
    board.clock.advance_us(10000)
    sizes.clear()
    imu.read()
    return sizes


def test_the_read_time_is_the_drivers_transfers(params):
    """The simulated read costs what the real driver's transfers of a 10 ms read take on the bus."""
    fifo = params.replace(**FIFO_READ)
    transfers = driver_transfers(fifo)
    expected = sum(i2c_read_us(n, 400e3, 25.0) for n in transfers)
    assert Timing(fifo).imu_read_us(2) == pytest.approx(expected)
    # FIFO count, two 14-byte samples, AK8963, full-scale pair, a checked register
    assert sum(transfers) == 41


def test_the_newest_read_is_the_drivers_transfers(params):
    """The shipped read: INT_STATUS and the AK8963 before the 14 output bytes, then the checks; only the
    part after the sample stands between it and the PWM."""
    assert params.timing.imu_read == "newest"
    transfers = driver_transfers(params)
    assert transfers == [1, 8, 14, 2, 1]
    timing = Timing(params)
    assert timing.imu_read_us(1) == pytest.approx(sum(i2c_read_us(n, 400e3, 25.0) for n in transfers))
    assert (timing.before_sample_us() == pytest.approx(i2c_read_us(1, 400e3, 25.0)
                                                       + i2c_read_us(8, 400e3, 25.0)))


def test_read_and_compute_move_the_virtual_clock(params):
    board = SimBoard(params, lean_deg=2.0, ideal_sensors=True)
    board.clock.sleep_until_us(100_000)
    lean_before = board.truth()["true_lean_deg"]
    board.imu.read()
    read_us = board.clock.now_us() - 100_000
    assert read_us == round(Timing(params).imu_read_us(1))  # the first read finds one sample
    assert board.truth()["true_lean_deg"] > lean_before  # the bike fell on meanwhile
    assert board.plant.t_s == pytest.approx(board.clock.now_us() * 1e-6)  # truth() caught the plant up
    board.wheel_motor.set_pwm(10)
    assert board.clock.now_us() - 100_000 - read_us == params.timing.compute_us
    board.wheel_motor.set_pwm(20)  # a second write in the same step computes nothing new
    assert board.clock.now_us() - 100_000 - read_us == params.timing.compute_us
    ideal = SimBoard(ideal_hardware(params), lean_deg=2.0, ideal_sensors=True)
    ideal.imu.read()
    ideal.wheel_motor.set_pwm(10)
    assert ideal.clock.now_us() == 0


def test_a_sample_is_the_truth_of_its_delay_earlier(params):
    """At 100 Hz output data rate the chip's samples fall at 5, 15, 25 ms...; a read at 203 ms gets the
    one of 195 ms, whose gyro is the truth 5.9 ms before it (DLPF 41 Hz)."""
    p = params.replace(timing__imu_sample_rate_hz=100.0, timing__imu_dlpf_hz=41)
    board = SimBoard(p, lean_deg=2.0, ideal_sensors=True)
    board.clock.sleep_until_us(203_000)
    measured = board.imu.read().gyr[0]
    reference = SimBoard(ideal_hardware(p), lean_deg=2.0, ideal_sensors=True)  # the same fall, unobserved
    reference.clock.sleep_until_us(189_100)
    then = reference.plant.truth()["lean_rate_rad_s"]
    reference.clock.sleep_until_us(190_100)
    a_millisecond_later = reference.plant.truth()["lean_rate_rad_s"]
    quantum = 500.0 / 32768 * 3.14159 / 180  # the gyro's LSB at 500 deg/s
    assert measured == pytest.approx(then, abs=quantum)
    assert abs(a_millisecond_later - then) > 3 * quantum  # a millisecond off would show


def test_fifo_samples_are_averaged(params):
    """At 200 Hz a read every 10 ms averages the FIFO's two samples (at 2.5 and 7.5 ms past the tick),
    each the truth 2.9 ms earlier (DLPF 184 Hz)."""
    params = params.replace(**FIFO_READ)
    board = SimBoard(params, lean_deg=2.0, ideal_sensors=True)
    board.clock.sleep_until_us(190_000)
    board.imu.read()
    board.clock.sleep_until_us(200_000)
    measured = board.imu.read().gyr[0]
    reference = SimBoard(ideal_hardware(params), lean_deg=2.0, ideal_sensors=True)
    rates = []
    for t_us in (192_500 - 2_900, 197_500 - 2_900):
        reference.clock.sleep_until_us(t_us)
        rates.append(reference.plant.truth()["lean_rate_rad_s"])
    quantum = 500.0 / 32768 * 3.14159 / 180
    assert measured == pytest.approx(sum(rates) / 2, abs=quantum)
    assert abs(rates[1] - rates[0]) > 4 * quantum  # the mean is not either sample


def latency_ms(params, **timing):
    p = params.replace(**{"timing__" + k: v for k, v in timing.items()})
    m = simulate(p, Scenario(lean_deg=2.0, duration_s=2.0, push_torque_n_m=0.0, ideal_sensors=True)).metrics
    # a reversal adds its dead time; the median is the path itself
    return m["hardware"]["latency_ms"]["median"], m


def test_latency_follows_its_sources(params):
    fifo = params.replace(**FIFO_READ)
    base, m = latency_ms(fifo)
    assert m["overruns"] == 0
    # The FIFO's two samples are 5 ms old on average, + 2.9 ms gyro DLPF; the command is written 1.42 ms
    # (read) + 0.3 ms (compute) after the tick and reaches the pins at the next 1 kHz PWM period (at 2.5 ms).
    assert base == pytest.approx(5.0 + 2.9 + 2.5, abs=1e-6)
    assert latency_ms(fifo, actuation_delay_us=3000.0)[0] == pytest.approx(base + 3.0, abs=1e-6)
    assert latency_ms(fifo, imu_dlpf_hz=41)[0] == pytest.approx(base + 3.0, abs=1e-6)  # 5.9 ms instead of 2.9


def test_latency_of_the_newest_sample(params):
    """The shipped read: INT_STATUS (39 clocks) and the AK8963 (102) take 402 us from the tick (whole us),
    so the newest 8 kHz sample is the one of 312.5 us, the truth 0.97 ms before it (DLPF 250 Hz); the output
    bytes (156 clocks), the full-scale pair (48) and a register (39), each + 25 us, end the read at 1.085 ms,
    the write follows 0.3 ms later and reaches the pins at the PWM period starting 1.5 ms after the tick."""
    base, m = latency_ms(params)
    assert m["overruns"] == 0
    assert base == pytest.approx(1.5 - (0.3125 - 0.97), abs=1e-6)
    assert base <= 3.0
    # 0.2 ms more computing misses that period start: the next is 1 ms later.
    assert latency_ms(params, compute_us=500.0)[0] == pytest.approx(base + 1.0, abs=1e-6)


def test_bridge_adds_its_frames(params):
    """Through the Nano: the IMU frame (31 bytes) and SET_OUTPUTS (12 bytes) at 115200 baud, 10 bits each;
    the chip's read moves from the Pi to the Nano (it still delays the samples)."""
    p = ideal_actuator(params.replace(**FIFO_READ))
    direct = latency_ms(p)[0]
    bridged = latency_ms(p, bridge_baud=115200)[0]
    assert bridged - direct == pytest.approx((31 + 12) * 10 / 115.2, abs=1e-3)  # the clock counts whole us


def test_a_step_longer_than_the_period_overruns(params):
    _, m = latency_ms(params, compute_us=12000.0)  # 12 ms of computing in a 10 ms period: every step overruns
    assert m["overruns"] >= m["loop"]["iterations"] - 1 > 50 and m["loop"]["skipped_periods"] >= m["overruns"]

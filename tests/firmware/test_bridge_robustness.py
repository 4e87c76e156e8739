"""The bridge firmware in simavr under the faults a bike sees: a link watchdog on time, a register table
that survives a brown-out, full scale reported for the handshake, saturation flagged, and an HC-05 byte
stream that cannot starve the IMU stream or the Pi's commands. All waiting is in simulated time."""

import random

import pytest

from sbmb.hal.bridge import protocol as P

BOOT_US = 150000
IMU_PERIOD_US = 10000


def session(harness):
    from sbmb.sim.simavr_harness import PortSession

    return PortSession(harness)


def drain(port, decoder):
    return [(t, seq, P.decode_payload(t, payload)) for t, seq, payload in decoder.feed(port.read_all())]


def status_of(port, decoder, seq=100):
    port.write(P.encode(P.GET_STATUS, seq))
    for _ in range(20):
        port.step(2000)
        for t, _seq, fields in drain(port, decoder):
            if t == P.STATUS:
                return dict(zip(P.field_names(P.STATUS), fields))
    raise AssertionError("no STATUS")


def booted(harness):
    port = session(harness)
    decoder = P.FrameDecoder()
    port.step(BOOT_US)
    frames = drain(port, decoder)
    return port, decoder, frames


def test_reset_is_confirmed_by_polling_so_the_stream_starts_within_30_ms(harness):
    """The chip answers again 10 ms after H_RESET here; the old firmware waited a blind 100 ms."""
    port, decoder, frames = booted(harness)
    first_imu_us = [f[2][0] for f in frames if f[0] == P.IMU][0]
    assert first_imu_us < 30000
    status = [dict(zip(P.field_names(P.STATUS), f[2])) for f in frames if f[0] == P.STATUS][0]
    assert (status["fw_major"], status["accel_range_g"], status["gyro_range_dps"]) == (2, 4, 500)
    port.close()


def test_link_watchdog_stops_the_motors_200_ms_after_the_last_command_never_later(harness):
    """The deadline is checked every 128 us in Timer2's interrupt, from the moment the frame is taken;
    the old millisecond check with `>` stopped the motors up to 2 ms late."""
    port, decoder, _ = booted(harness)
    port.write(P.encode(P.ARM, 0, 1))
    port.step(5000)
    rng = random.Random(4)
    delays = []
    for i in range(6):
        harness.step(rng.uniform(0, 10000))  # a random phase against the IMU reads and the timers
        harness.take_events()
        port.write(P.set_outputs(i + 1, 150 + i, 0, 90))
        port.step(250000)
        events = harness.take_events()
        on = [e[-1] for e in events if e[0] == "pwm" and e[1] == "wheel" and e[2] == 150 + i][0]
        off = [e[-1] for e in events if e[0] == "pwm" and e[1] == "wheel" and e[2] == 0][0]
        delays.append(off - on)
        port.write(P.encode(P.ARM, 10 + i, 1))  # the watchdog disarmed it: arm again
        port.step(5000)
        drain(port, decoder)
    # from the PWM write, a few microseconds after the frame was taken and the deadline set
    assert all(199980 <= d <= 200200 for d in delays), delays
    assert status_of(port, decoder)["link_timeouts"] == 6
    port.close()


def test_a_changed_full_scale_is_repaired_and_its_sample_dropped(harness):
    port, decoder, _ = booted(harness)
    harness.set_imu((100, 200, 8192), 0, (1, 2, 3))
    port.step(50000)
    drain(port, decoder)
    harness.set_register(0x1C, 0x00)  # ACCEL_CONFIG back to +-2 g behind the firmware's back
    port.step(50000)
    frames = drain(port, decoder)
    times = [f[2][0] for f in frames if f[0] == P.IMU]
    gaps = sorted(round((b - a) / IMU_PERIOD_US) for a, b in zip(times, times[1:]))
    assert gaps == [1] * (len(gaps) - 1) + [2]  # exactly that sample missing
    assert (P.ERROR, (P.ERR_IMU_REPAIRED, 0x1C)) in [(f[0], f[2]) for f in frames]
    assert harness.state()["accel_config"] == 0x08
    assert status_of(port, decoder)["imu_repairs"] == 1
    port.close()


def test_a_brown_out_is_ridden_through_and_the_chip_reconfigured(harness):
    """The chip restarts at +-2 g with its bypass off (no magnetometer); the firmware finds it at the
    next successful read, restores the table and the AK8963, stays armed and keeps streaming."""
    port, decoder, _ = booted(harness)
    port.write(P.encode(P.ARM, 0, 1))
    port.step(20000)
    drain(port, decoder)
    harness.brown_out()
    for k in range(10):  # the Pi keeps talking: the link watchdog stays fed
        port.write(P.encode(P.HEARTBEAT, 1 + k))
        port.step(10000)
    frames = drain(port, decoder)
    errors = [f[2] for f in frames if f[0] == P.ERROR]
    # both scales reset: one repair
    assert errors in ([(P.ERR_IMU_REPAIRED, 0x1B)], [(P.ERR_IMU_REPAIRED, 0x1C)])
    imu = [f[2] for f in frames if f[0] == P.IMU]
    assert len(imu) >= 7 and any(f[11] & P.MAG_NEW for f in imu[-3:])
    status = status_of(port, decoder)
    assert status["flags"] & (P.FLAG_ARMED | P.FLAG_IMU_OK | P.FLAG_MAG_OK) == 7
    assert (status["imu_repairs"] == 1 and status["i2c_errors"] >= 1
            and harness.state()["accel_config"] == 0x08)
    port.close()


def test_saturated_axes_are_flagged_in_the_imu_frame(harness):
    port, decoder, _ = booted(harness)
    harness.set_imu((32767, 0, 8192), 0, (0, -32768, 0))
    port.step(30000)
    status = [f[2][11] for f in drain(port, decoder) if f[0] == P.IMU][-1]
    assert status & P.ACC_CLIPPED and status & P.GYR_CLIPPED
    port.close()


@pytest.mark.parametrize("stream", [b"S", b"\xff"])
def test_a_continuous_hc05_stream_cannot_starve_the_imu_or_the_pi(harness, stream):
    """1 s of back-to-back bytes at 9600 baud while the Pi commands every 10 ms. Before the budget the
    IMU stream fell to ~30 Hz, Pi bytes were lost and misframed RC bytes (not in the stream) reached
    the Pi; now the Nano takes its burst and stops listening until the line is idle."""
    port, decoder, _ = booted(harness)
    port.write(P.encode(P.ARM, 0, 1))
    port.step(5000)
    drain(port, decoder)
    before = status_of(port, decoder, seq=1)
    harness.rc_stream(stream)
    sent0 = harness.state()["rc_sent"]
    frames, applied = [], 0
    harness.take_events()
    for k in range(100):
        port.write(P.set_outputs(2 + k, 10 + k, 0, 90))
        port.step(IMU_PERIOD_US)
        frames += drain(port, decoder)
        applied += sum(1 for e in harness.take_events() if e[0] == "pwm" and e[1] == "wheel"
                       and e[2] == 10 + k)
    sent = harness.state()["rc_sent"] - sent0
    harness.rc_stream(None)
    rc = b"".join(f[2][0] for f in frames if f[0] == P.RC_BYTES)
    imu = [f for f in frames if f[0] == P.IMU]
    after = status_of(port, decoder, seq=200)
    assert sent > 900  # the stream really ran: 960 bytes/s
    assert len(imu) >= 99
    assert applied >= 99 and after["rx_bad_crc"] == before["rx_bad_crc"]  # the Pi's commands all got through
    assert 1 <= len(rc) <= 3 + 50 and set(rc) <= set(stream)  # the budget, and not one misframed byte
    assert after["flags"] & P.FLAG_ARMED
    port.step(200000)  # the stream stopped: the line is idle, the Nano listens again
    drain(port, decoder)
    harness.rc(b"F")
    port.write(P.encode(P.HEARTBEAT, 250))
    port.step(20000)
    assert b"F" in b"".join(f[2][0] for f in drain(port, decoder) if f[0] == P.RC_BYTES)
    port.close()

"""Bring-up's IMU steps: the bus and chips, the mounting, the gyro's sign against the accelerometer."""

import math

from sbmb.bringup import mounting
from sbmb.bringup.result import Result, StepFailed, fmt_vec, record, still_mean
from sbmb.hal.ak8963 import ADDRESS as AK8963_ADDRESS
from sbmb.hal.ak8963 import WIA as AK8963_WIA
from sbmb.hal.ak8963 import WIA_VALUE
from sbmb.hal.alignment import parse_alignment
from sbmb.hal.i2c_device import I2CDevice, new_counters
from sbmb.hal.mpu9250 import INT_PIN_CFG, PARTS, PWR_MGMT_1, USER_CTRL, WHO_AM_I

ADDRESSES = (0x68, 0x69)
WIRING_HINT = ("check the MPU-9250's wiring: VCC to 3.3 V, GND, SDA to %s, SCL to %s (and the I2C bus is "
               "enabled: dtparam=i2c_arm=on)")
GYRO_CHECK_S = 4.0
MIN_SWING_DEG = 10.0     # the swing the gyro check needs
GYRO_RATIO = (0.7, 1.4)  # gyro-integrated angle / accelerometer angle of a good chip (hands move the IMU)


def probe_i2c(bus, imu, pins=("GPIO2", "GPIO3")):
    """The bus step on a bus of MicroPython's shape: WHO_AM_I at the board file's address, then the
    other one (AD0); the part; its AK8963 through the bypass. `imu`: the board file's [imu] (address,
    mag)."""
    counters = new_counters(())
    configured = imu["address"]
    found = None
    for address in [configured] + [a for a in ADDRESSES if a != configured]:
        who = I2CDevice(bus, address, "MPU-9250", counters).probe_byte(WHO_AM_I)
        if who is not None:
            found = (address, who)
            break
    if found is None:
        return Result(False, "no MPU-9250 answers at 0x68 or 0x69: " + WIRING_HINT % pins, stop=True)
    address, who = found
    name, has_mag = PARTS.get(who, ("an unknown part", None))
    fix = {}
    seen = "WHO_AM_I (0x75) reads 0x%02X: %s at 0x%02X (AD0 %s)" % (who, name, address,
                                                                   "low" if address == 0x68 else "high")
    if address != configured:
        seen += "; the board file says 0x%02X: [imu] address = 0x%02X (or wire AD0 %s)" % (
            configured, address, "to 3.3 V" if configured == 0x69 else "to GND")
        fix["imu"] = {"address": address}
    if has_mag is None:
        return Result(False, seen + "; expected 0x71 (MPU-9250) or 0x73 (MPU-9255): sbmb cannot drive it",
                      fix, stop=True)
    if not has_mag:
        if imu.get("mag", True):
            fix.setdefault("imu", {})["mag"] = False
            seen += "; it has no magnetometer: [imu] mag = false"
        return Result(not fix, seen, fix)
    if not imu.get("mag", True):
        return Result(not fix, seen + "; the magnetometer is not used ([imu] mag = false)", fix)
    device = I2CDevice(bus, address, "MPU-9250", counters)
    device.write_byte(PWR_MGMT_1, 0x01)  # awake, PLL clock
    device.write_byte(USER_CTRL, 0x00)   # internal I2C master off ...
    device.write_byte(INT_PIN_CFG, 0x02)  # ... and the bypass on: the AK8963 on our bus
    wia = I2CDevice(bus, AK8963_ADDRESS, "AK8963", counters).probe_byte(AK8963_WIA)
    if wia != WIA_VALUE:
        return Result(False,
                      seen + "; no AK8963 answers at 0x0C through the bypass (WIA %s, expected 0x48): a part "
                      "sold as an MPU-9250 without one? [imu] mag = false runs without"
                      % ("none" if wia is None else "0x%02X" % wia), fix)
    return Result(not fix, seen + "; AK8963 WIA 0x48 at 0x0C through the bypass", fix)


def bridge_status(board):
    """The bus step on the bridge board: what the Nano found at its start (its STATUS)."""
    from sbmb.hal.bridge import protocol as P

    status = board.link.status
    who = status["who_am_i"]
    name = PARTS.get(who, ("an unknown part",))[0]
    seen = "the Nano reports WHO_AM_I 0x%02X: %s at 0x68" % (who, name)
    if not status["flags"] & P.FLAG_MAG_OK:
        return Result(True, seen + "; no AK8963 (no heading; balancing does not need one)")
    return Result(True, seen + "; AK8963 ready, fuse ROM ASA %d %d %d" % (status["asa_x"], status["asa_y"],
                                                                         status["asa_z"]))


def check_mounting(ctx):
    """Upright, tilted right, tilted forward: the chip's 90-degree mounting -> [imu] alignment."""
    board, person, rate, g = ctx.board, ctx.person, ctx.rate_hz, ctx.params.bike.g_m_s2
    person.do("upright", "Hold the bike upright (as it rides, both wheels in line) and still.")
    up = still_mean(board, 1.0, rate, g, "upright")
    person.do("tilt_right", "Tilt the bike to its right (right side down) by about 45 deg and hold it still.")
    right = still_mean(board, 1.0, rate, g, "tilted right")
    person.do("tilt_forward",
              "Tilt the bike forward (front wheel down, nose first) by about 45 deg and hold it "
              "still.")
    forward = still_mean(board, 1.0, rate, g, "tilted forward")
    correction, problem = mounting.find_correction(up, right, forward)
    readings = "upright %s, right %s, forward %s m/s^2" % (fmt_vec(up), fmt_vec(right), fmt_vec(forward))
    if correction is None:
        return Result(False, "%s (%s)" % (problem, readings), stop=True)
    configured = parse_alignment(ctx.setting("imu", "alignment"), "[imu] alignment")
    truth = mounting.true_alignment(correction, configured)
    where = mounting.describe(truth)
    if truth == configured:
        return Result(True, "gravity as expected in all three poses (%s): %s, as [imu] alignment says"
                      % (readings, where))
    return Result(False, "the readings (%s) do not fit [imu] alignment = %s: %s, so [imu] alignment = %s"
                  % (readings, mounting.alignment_text(configured), where, mounting.alignment_text(truth)),
                  {"imu": {"alignment": mounting.format_alignment(truth)}})


def _swing(still, samples, axis, angle_of):
    """(accelerometer's largest swing from the start [deg], the gyro's integral at that instant [deg]);
    the gyro's bias from the still samples before."""
    bias = sum(s.gyr[axis] for _, s in still) / len(still)
    start = angle_of(samples[0][1].acc)
    integral, best, at_best = 0.0, 0.0, 0.0
    previous = samples[0][0]
    for t, s in samples:
        integral += (s.gyr[axis] - bias) * (t - previous)
        previous = t
        swing = angle_of(s.acc) - start
        if abs(swing) > abs(best):
            best, at_best = swing, integral
    return math.degrees(best), math.degrees(at_best)


def check_gyro_sign(ctx):
    """The gyro's roll and pitch rates integrated against the accelerometer's angles over two swings."""
    board, person, rate = ctx.board, ctx.person, ctx.rate_hz
    person.do("upright", "Hold the bike upright and still again.")
    found = []
    for action, text, axis, name, angle_of in (
            ("roll_right_and_back",
             "After Enter, within %.0f s: tilt the bike right by about 30 deg and back "
             "upright, smoothly.", 0, "roll (x)", lambda a: math.atan2(-a[1], -a[2])),
            ("pitch_forward_and_back",
             "After Enter, within %.0f s: tilt the bike forward by about 30 deg and "
             "back, smoothly.", 1, "pitch (y)", lambda a: math.atan2(a[0], -a[2]))):
        still = record(board, 0.5, rate)
        person.do(action, text % GYRO_CHECK_S)
        accel_deg, gyro_deg = _swing(still, record(board, GYRO_CHECK_S, rate), axis, angle_of)
        if abs(accel_deg) < MIN_SWING_DEG:
            raise StepFailed("%s: the accelerometer saw a swing of only %.1f deg: tilt by about 30 deg "
                             "within the %.0f s" % (name, accel_deg, GYRO_CHECK_S))
        ratio = gyro_deg / accel_deg
        found.append("%s: accelerometer %+.1f deg, gyro %+.1f deg" % (name, accel_deg, gyro_deg))
        if ratio < 0:
            return Result(False,
                          "%s: the gyro turns the other way than the accelerometer: the chip's axes are one "
                          "frame, so the driver or firmware maps them differently; report it" % found[-1],
                          stop=True)
        if not GYRO_RATIO[0] <= ratio <= GYRO_RATIO[1]:
            return Result(False,
                          "%s: the gyro's angle is %.2f x the accelerometer's: check [imu] gyro_range_dps "
                          "against the chip's full scale" % (found[-1], ratio), stop=True)
    return Result(True, "; ".join(found) + ": same signs")

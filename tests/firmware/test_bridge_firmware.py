"""The bridge firmware, built with the Debian AVR toolchain, running in simavr behind a pty, driven through
the Python bridge HAL. All waiting is in simulated time (the harness only runs on `step`)."""

import json
import os
import random
import re
import subprocess

import pytest

from sbmb.boards import load_board_config
from sbmb.errors import SensorFault
from sbmb.hal.bridge import protocol as P
from sbmb.hal.bridge.board import open_bridge_board
from sbmb.sim.simavr_harness import FIRMWARE_DIR, HarnessClock, PortSession

VECTORS = json.load(open(os.path.join(FIRMWARE_DIR, "protocol_vectors.json")))
BOOT_US = 150000  # MPU reset (100 ms) and set-up


def open_port(harness):
    return PortSession(harness)


def frames_from(port, decoder):
    return decoder.feed(port.read_all())


def status_of(harness, port, decoder, seq=100):
    """Asks for STATUS and returns the reply as a dict (other frames read meanwhile are dropped)."""
    frames_from(port, decoder)
    port.write(P.encode(P.GET_STATUS, seq))
    for _ in range(20):
        port.step(2000)
        for t, _s, payload in frames_from(port, decoder):
            if t == P.STATUS:
                return dict(zip(P.field_names(P.STATUS), P.decode_payload(t, payload)))
    raise AssertionError("no STATUS")


@pytest.fixture
def board(harness):
    config = load_board_config("bridge")
    clock = HarnessClock(harness)
    b = open_bridge_board(config, port=harness.port, clock=clock, alignment=("+x", "+y", "+z"))
    clock.written = lambda: b.link.tx_bytes
    yield b
    b.close()


def test_size_report_within_the_nano(firmware):
    sizes = re.findall(r"(\S+\.elf): flash (\d+) / 30720 B .*static RAM (\d+) / 1536 B", firmware["size"])
    assert {name for name, _, _ in sizes} == {"sbmb_bridge.elf", "rc_standalone.elf"}
    for _, flash, ram in sizes:
        assert 0 < int(flash) <= 30720 and 0 < int(ram) <= 1536


def test_build_fails_over_the_flash_limit(firmware):
    proc = subprocess.run(["make", "-s", "-C", FIRMWARE_DIR, "BUILD=" + firmware["build"], "FLASH_LIMIT=4000",
                           "-W", os.path.join(FIRMWARE_DIR, "sbmb_bridge", "sbmb_bridge.ino"),
                           os.path.join(firmware["build"], "sbmb_bridge.elf")], capture_output=True,
                          text=True)
    assert proc.returncode != 0 and "over the limit" in proc.stderr
    assert not os.path.exists(os.path.join(firmware["build"], "sbmb_bridge.elf"))
    subprocess.run(["make", "-s", "-C", FIRMWARE_DIR, "BUILD=" + firmware["build"], "firmware"], check=True,
                   capture_output=True)


def test_host_build_of_the_frame_parser_matches_the_vectors(firmware):
    lines = ([v["hex"] for v in VECTORS["valid"]] + [v["hex"] for v in VECTORS["invalid"]]
             + [VECTORS["stream"]["hex"]])
    out = subprocess.run([firmware["frame_vectors"]], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout
    results, current = [], []
    for line in out.splitlines():
        if line.startswith("end "):
            results.append(current)
            current = []
        else:
            current.append(tuple(line.split()[1:]))
    assert len(results) == len(lines)
    for vector, frames in zip(VECTORS["valid"], results):
        data = bytes.fromhex(vector["hex"])
        assert (frames == [(str(vector["type"]),
                            str(vector["seq"])) + ((data[4:-2].hex(),) if data[4:-2] else ())])
    for vector, frames in zip(VECTORS["invalid"], results[len(VECTORS["valid"]):]):
        # CRC-valid: the parser passes them on
        expect_frame = vector["reject"] in ("bad_payload", "unknown_type")
        assert len(frames) == (1 if expect_frame else 0), vector["name"]
    stream_frames = results[-1]
    def fields(frame):
        payload = frame[4:-2]
        return (str(frame[3]),) + ((payload.hex(),) if payload else ())
    assert [f[1:] for f in stream_frames] == [fields(bytes.fromhex(h)) for h in VECTORS["stream"]["frames"]]


def test_board_opens_reads_status_and_arms(harness, board):
    status = board.link.status
    assert (status["fw_major"], status["who_am_i"]) == (2, 0x71)
    assert (status["accel_range_g"], status["gyro_range_dps"]) == (4, 500)  # read back from the chip
    assert status["flags"] & (P.FLAG_ARMED | P.FLAG_IMU_OK | P.FLAG_MAG_OK) == 7
    assert (board.imu.asa == pytest.approx(((176 - 128) / 256 + 1, (177 - 128) / 256 + 1,
                                            (165 - 128) / 256 + 1)))
    state = harness.state()
    assert state["led"] == 1
    assert state["wdtcsr"] & 0x2F == 0x08 | 0x04  # hardware watchdog on (WDE), 250 ms (WDP2)
    assert state["resets"] == 0


@pytest.mark.parametrize("vector", [v for v in VECTORS["valid"] if v["type"] == P.SET_OUTPUTS],
                         ids=lambda v: v["name"])
def test_set_outputs_vectors_reach_the_pins(harness, vector):
    port = open_port(harness)
    port.step(BOOT_US)
    port.write(bytes.fromhex(VECTORS["valid"][3]["hex"]))  # arm
    port.step(5000)
    port.write(bytes.fromhex(vector["hex"]))
    port.step(5000)
    s = harness.state()
    f = vector["fields"]
    assert ((s["wheel"], s["in1"], s["in2"]) == (abs(f["wheel_pwm"]), int(f["wheel_pwm"] > 0),
                                                 int(f["wheel_pwm"] < 0)))
    assert ((s["drive"], s["in3"], s["in4"]) == (abs(f["drive_pwm"]), int(f["drive_pwm"] > 0),
                                                 int(f["drive_pwm"] < 0)))
    assert s["servo"] == pytest.approx(544 + 1856 * f["servo_cdeg"] / 18000, abs=0.5)
    port.close()


def test_pwm_follows_the_command_frame(harness, board):
    """Each SET_OUTPUTS changes the wheel PWM after its bytes entered the UART (latency: sbmb bench)."""
    harness.take_events()
    for pwm in (17, -80, 255, 0):
        board.wheel_motor.set_pwm(pwm)
        harness.step(5000)
        events = harness.take_events()
        rx = [e for e in events if e[0] == "rx"]
        pwm_events = [e for e in events if e[0] == "pwm" and e[1] == "wheel"]
        assert rx and pwm_events and pwm_events[-1][2] == abs(pwm)
        assert pwm_events[-1][-1] > rx[0][-1]


def test_imu_values_reach_the_board_in_si_units(harness, board):
    harness.set_imu((8192, -4096, 0), 0, (655, 0, -655))
    harness.set_mag((100, -200, 300))
    harness.step(30000)
    sample = board.imu.read()
    g = 9.80665
    assert sample.acc == pytest.approx((g, -g / 2, 0.0))
    assert sample.gyr == pytest.approx((0.17453, 0.0, -0.17453), abs=1e-4)
    mag_seen = sample.mag
    for _ in range(3):
        mag_seen = mag_seen or board.imu.read().mag
    asa = board.imu.asa
    assert mag_seen == pytest.approx((-200 * 0.15 * asa[1], 100 * 0.15 * asa[0], -300 * 0.15 * asa[2]))


def test_60_s_of_streaming_no_frame_lost_or_misread(harness):
    """6000 samples, each with distinct register values set between two firmware reads."""
    port = open_port(harness)
    decoder = P.FrameDecoder()
    port.step(BOOT_US)
    frames = [f for f in frames_from(port, decoder) if f[0] == P.IMU]
    # the firmware's read phase [us, its clock = sim time]
    t_first = P.decode_payload(P.IMU, frames[-1][2])[0]
    # from the next instant half way between two reads on, change the registers between reads
    t0 = t_first + 5000 + 10000 * -(-(harness.t_us - t_first - 5000) // 10000)
    port.run_until(t0)
    frames_from(port, decoder)  # the frames still on their way at the end of the boot step
    seqs, keys = [], []
    for k in range(6000):
        harness.set_imu((k, -k, 8192 + k % 1000), k % 300, (3 * k % 30000, -(k % 20000), 7))
        harness.set_mag((k % 30000, -(k % 30000), 1))
        port.run_until(t0 + 10000 * (k + 1))
        for t, seq, payload in frames_from(port, decoder):
            if t != P.IMU:
                continue
            f = P.decode_payload(t, payload)
            key = f[1]
            mag = f[8:11] if not f[11] & P.MAG_NEW else (key % 30000, -(key % 30000), 1)
            assert (f[1:11] == (key, -key, 8192 + key % 1000, key % 300, 3 * key % 30000, -(key % 20000),
                                7) + mag)
            seqs.append(seq)
            keys.append(key)
    assert keys == list(range(keys[0], keys[0] + len(keys)))
    assert len(keys) >= 5999
    assert all((b - a) & 0xFF == 1 for a, b in zip(seqs, seqs[1:]))
    assert decoder.bad_crc == decoder.bad_length == decoder.skipped == 0
    status = status_of(harness, port, decoder)
    assert status["imu_missed"] == 0 and status["i2c_errors"] == 0
    port.close()


def test_link_watchdog_stops_and_disarms_until_a_fresh_arm(harness, board):
    harness.take_events()
    board.wheel_motor.set_pwm(120)
    board.drive_motor.set_pwm(-60)
    harness.step(5000)
    last_command_us = [e for e in harness.take_events() if e[0] == "pwm" and e[1] == "drive"][-1][-1]
    assert harness.state()["wheel"] == 120
    harness.step(300000)  # the Pi goes quiet
    off = [e for e in harness.take_events() if e[0] == "pwm" and e[1] == "wheel" and e[2] == 0]
    assert off and 200000 <= off[0][-1] - last_command_us <= 215000
    s = harness.state()
    assert (s["wheel"], s["drive"], s["in1"], s["in4"], s["led"]) == (0, 0, 0, 0, 0)
    with pytest.raises(SensorFault, match="link watchdog"):
        board.imu.read()
    board.wheel_motor.set_pwm(99)  # refused while disarmed
    harness.step(5000)
    board.link.poll()
    assert harness.state()["wheel"] == 0 and board.link.error_codes.get(P.ERR_NOT_ARMED)
    board.arm()
    board.wheel_motor.set_pwm(98)
    harness.step(5000)
    assert harness.state()["wheel"] == 98
    assert board.link.status["link_timeouts"] == 1


def test_garbage_truncated_and_bad_frames_dropped_and_counted(harness):
    port = open_port(harness)
    decoder = P.FrameDecoder()
    port.step(BOOT_US)
    before = status_of(harness, port, decoder, seq=1)
    for v in VECTORS["invalid"]:
        port.write(bytes.fromhex(v["hex"]))
    port.write(bytes.fromhex(VECTORS["stream"]["hex"]))  # two valid frames inside garbage
    port.step(20000)
    frames_from(port, decoder)
    after = status_of(harness, port, decoder, seq=2)
    assert after["rx_ok"] - before["rx_ok"] == 2 + 1  # the stream's two frames and the GET_STATUS
    assert after["rx_bad_crc"] - before["rx_bad_crc"] >= 3
    assert after["rx_bad_length"] - before["rx_bad_length"] == 2  # LEN 33, and 5 bytes for SET_OUTPUTS
    assert after["rx_unknown"] - before["rx_unknown"] == 1
    assert harness.state()["wheel"] == 0  # the stream's SET_OUTPUTS arrived while disarmed
    port.close()


def test_fuzz_5000_corrupt_frames_none_accepted_firmware_still_answers(harness):
    rng = random.Random(5)
    port = open_port(harness)
    decoder = P.FrameDecoder()
    port.step(BOOT_US)
    port.write(P.encode(P.ARM, 0, 1))
    port.step(5000)
    before = status_of(harness, port, decoder, seq=1)
    checker = P.FrameDecoder()
    sent_valid = 0
    batch = bytearray()
    harness.take_events()
    for i in range(5000):
        valid = (P.set_outputs(i & 0xFF, rng.randint(1, 255), rng.randint(1, 255), rng.uniform(0, 180))
                 if i % 2 else P.encode(P.ARM, i & 0xFF, 1))
        kind = rng.randrange(4)
        bad = bytearray(valid)
        if kind == 0:
            for b in rng.sample(range(len(bad) * 8), rng.randint(1, 3)):
                bad[b // 8] ^= 1 << (b % 8)
        elif kind == 1:
            bad = bad[:rng.randrange(1, len(bad))] + bytes(P.MAX_FRAME)  # truncated, then idle-line zeros
        elif kind == 2:
            bad[rng.randrange(1, len(bad))] ^= rng.randrange(1, 256)
        else:
            bad = bytearray([P.SYNC]) + bytearray(rng.randrange(256) for _ in range(rng.randrange(1, 40)))
        assert checker.feed(bytes(bad)) == []  # really corrupt, by the Python decoder too
        checker.reset()
        batch += bad
        if i % 20 == 19:  # then a heartbeat that keeps the link watchdog fed
            batch += P.encode(P.HEARTBEAT, 0)
            sent_valid += 1
            port.write(bytes(batch))
            port.step(len(batch) * 95 + 2000)  # the wire time of the batch (93 us per byte in simavr)
            batch = bytearray()
            frames_from(port, decoder)
    port.step(50000)
    frames_from(port, decoder)
    after = status_of(harness, port, decoder, seq=2)
    assert after["rx_ok"] - before["rx_ok"] == sent_valid + 1
    # no corrupt command applied
    assert [e for e in harness.take_events() if e[0] == "pwm" and e[2] != 0] == []
    s = harness.state()
    assert s["resets"] == 0 and s["wheel"] == 0
    assert after["flags"] & P.FLAG_ARMED  # still armed, still answering
    port.close()


def test_imu_fault_disarms_and_the_board_reports_it(harness, board):
    harness.chip(False)
    with pytest.raises(SensorFault, match="no IMU frame"):
        for _ in range(30):
            board.imu.read()
    harness.step(150000)  # 10 failed reads in a row: the Nano gives the IMU up and disarms
    board.link.poll()
    assert harness.state()["led"] == 0
    assert board.link.error_codes.get(P.ERR_IMU_FAULT)
    with pytest.raises(SensorFault, match="MPU-9250 fault"):
        board.imu.read()


def test_rc_bytes_are_forwarded_to_the_board(harness, board):
    harness.rc(b"F")
    harness.rc(b"R")
    harness.step(20000)
    events = board.commands.poll()
    assert ("drive", 1.0) in events and ("steer_deg", 91.0) in events


def test_port_disappears_and_the_link_reconnects(harness, board):
    board.imu.read()
    board.clock.written = None  # the new pty counts from zero
    harness.unplug()
    with pytest.raises(SensorFault):
        for _ in range(10):
            board.imu.read()
    assert board.link.port_failures >= 1
    harness.plug()
    board.link.port_name = harness.port
    harness.step(600000)
    sample = board.imu.read()
    assert sample.acc is not None and board.link.reconnects == 1


def test_firmware_counts_sequence_gaps(harness):
    port = open_port(harness)
    decoder = P.FrameDecoder()
    port.step(BOOT_US)
    before = status_of(harness, port, decoder, seq=1)
    for seq in (10, 11, 13, 20):
        port.write(P.encode(P.HEARTBEAT, seq))
    port.step(10000)
    after = status_of(harness, port, decoder, seq=21)
    assert after["rx_seq_gaps"] - before["rx_seq_gaps"] == 8 + 1 + 6
    port.close()


def test_bench_prints_each_firmware_once(firmware):
    """The Makefile reports each ELF twice (after linking and in `size`); the benchmark printed both."""
    from benchmarks.bridge_latency import print_sizes

    assert firmware["size"].count("sbmb_bridge.elf:") == 2
    lines = []
    print_sizes(firmware["sizes"], out=lines.append)
    assert sum("sbmb_bridge.elf" in line for line in lines) == 1
    assert sum("rc_standalone.elf" in line for line in lines) == 1


def test_without_the_firmware_sources_the_harness_says_so_in_one_line(monkeypatch, tmp_path):
    from sbmb.errors import UserError
    from sbmb.sim import simavr_harness

    monkeypatch.setattr(simavr_harness, "FIRMWARE_DIR",
                        str(tmp_path / "no-checkout" / "firmware" / "arduino"))
    with pytest.raises(UserError) as err:
        simavr_harness.build_firmware(str(tmp_path / "build"))
    message = str(err.value)
    assert "firmware sources are not at" in message and "source checkout" in message and "\n" not in message

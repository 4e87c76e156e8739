"""`sbmb bench bridge_latency`: the bridge firmware in simavr (simulated time throughout).

- flash/RAM against the Nano's limits;
- SET_OUTPUTS-to-PWM latency at 115200 baud beside the 2 ms target and the frame's wire time (the
  physical floor);
- an HC-05 flood: the simulated bike balancing through the firmware (hardware in the loop, `sbmb run`'s
  loop) while a continuous byte stream runs into the HC-05 pin at 9600 baud, with the firmware's
  HC-05 budget and, built in the same run, without it (-DSBMB_RC_UNLIMITED, the old behaviour), beside
  the same ride without a stream: IMU frames per second at the Pi, RC bytes sent / forwarded /
  misframed (not in the stream), loop steps that overran their 10 ms.
Needs a source checkout (the firmware sources) and the Debian AVR/simavr packages.
"""

import os
import random
import tempfile

from sbmb.hal.bridge import protocol as P

NAME = "bridge_latency"
HELP = "bridge firmware in simavr: flash/RAM, command-to-PWM latency, HC-05 flood (simulated time)"
TARGET_US = 2000.0
SIMAVR_US_PER_BYTE = 93.0  # simavr's UART byte time at 115200 baud (it counts a parity bit)
WIRE_US_PER_BYTE = 10 / 115200 * 1e6  # 8N1 on a real line
FLASH_LIMIT, RAM_LIMIT = 30720, 1536
STREAM = b"S"  # the RC app's "stop", over and over: anything but it arriving at the Pi was misframed


def add_arguments(parser):
    parser.add_argument("--frames", type=int, default=200, help="commands to time (default 200)")
    parser.add_argument("--build", metavar="DIR", help="build directory (default: a temporary one)")
    parser.add_argument("--flood-s", type=float, default=6.0,
                        help="ride length with the HC-05 stream (default 6)")
    parser.add_argument("--no-flood", action="store_true", help="skip the HC-05 flood rides")


def measure(harness_path, elf_path, frames, seed=0):
    """Latencies [us] from the first byte of each SET_OUTPUTS entering the UART to the wheel's PWM change."""
    from sbmb.sim.simavr_harness import Harness, PortSession

    rng = random.Random(seed)
    h = Harness(harness_path, elf_path)
    port = PortSession(h)
    try:
        port.step(150000)
        port.write(P.encode(P.ARM, 0, 1))
        port.step(5000)
        port.read_all()
        latencies = []
        previous = 0
        for i in range(frames):
            h.step(rng.uniform(0, 10000))  # a random phase against the firmware's IMU reads
            h.take_events()
            pwm = previous
            while pwm == previous:
                pwm = rng.randint(1, 255) * rng.choice((1, -1))
            previous = pwm
            port.write(P.set_outputs((i + 1) & 0xFF, pwm, 0, 90))
            port.step(5000)
            events = h.take_events()
            rx = [e for e in events if e[0] == "rx"][0][-1]
            changed = [e for e in events if e[0] == "pwm" and e[1] == "wheel" and e[2] == abs(pwm)][0][-1]
            latencies.append(changed - rx)
            port.read_all()
        return latencies
    finally:
        port.close()
        h.close()


def flood_ride(harness_path, elf_path, seconds, stream):
    """Balances the simulated bike through the firmware for `seconds` after the 1 s calibration, with
    `stream` (bytes, or None) repeated back to back into the HC-05 from the start. Returns
    {imu_hz, rc_sent, rc_forwarded, rc_misframed, steps, overruns, reason}."""
    from sbmb.commands.run import ride
    from sbmb.control.controllers import make_controller
    from sbmb.control.gain_design import design_gains
    from sbmb.fusion.registry import make_estimator
    from sbmb.params import load_params
    from sbmb.sim.simavr_harness import Harness, bike_through_firmware

    params = load_params()
    harness = Harness(harness_path, elf_path)
    try:
        _sim, board, _coupling = bike_through_firmware(harness, params)
        clock = board.clock
        forwarded = bytearray()
        take = board.link.take_rc_bytes

        def tap():
            data = take()
            forwarded.extend(data)
            return data
        board.link.take_rc_bytes = tap
        if stream:
            harness.rc_stream(stream)
        t0, frames0, sent0 = clock.now_us(), board.link.imu_count, harness.state()["rc_sent"]
        try:
            result = ride(board, params, make_estimator("kalman2"),
                          make_controller("lqr-fast", params, design_gains(params)), duration_s=seconds)
        finally:
            board.close()
        elapsed_s = (clock.now_us() - t0) / 1e6
        sent = harness.state()["rc_sent"] - sent0
        return {"imu_hz": (board.link.imu_count - frames0) / elapsed_s, "rc_sent": sent,
                "rc_forwarded": len(forwarded),
                "rc_misframed": sum(1 for b in forwarded if b not in (stream or b"")),
                "steps": result["loop"]["iterations"], "overruns": result["loop"]["overruns"],
                "reason": result["reason"]}
    finally:
        harness.close()


def print_sizes(sizes, out=print):
    out("firmware (limits: %d B flash, %d B static RAM of the 2048 B)" % (FLASH_LIMIT, RAM_LIMIT))
    for name, (flash, ram) in sorted(sizes.items()):
        out("  %-18s flash %5d B (%.2f of the limit)  RAM %4d B (%.2f of the limit)"
            % (name, flash, flash / FLASH_LIMIT, ram, ram / RAM_LIMIT))


def run(args):
    from sbmb.sim.simavr_harness import build_firmware

    build = args.build or tempfile.mkdtemp(prefix="sbmb-fw-")
    paths = build_firmware(build)
    print_sizes(paths["sizes"])
    latencies = sorted(measure(paths["harness"], paths["bridge"], args.frames))
    n = len(latencies)
    mean = sum(latencies) / n
    frame_bytes = len(P.set_outputs(0, 0, 0, 90))
    print("SET_OUTPUTS (%d bytes) -> wheel PWM, %d commands, simulated time at 115200 baud"
          % (frame_bytes, n))
    print("  ours: mean %.0f us, median %.0f us, max %.0f us" % (mean, latencies[n // 2], latencies[-1]))
    print("  target 2000 us: max is %.2f of it" % (latencies[-1] / TARGET_US))
    wire_sim = frame_bytes * SIMAVR_US_PER_BYTE
    print("  floor: the frame's wire time %.0f us in simavr (%.0f us on a real 8N1 line); processing after "
          "the last byte: mean %.0f us, max %.0f us"
          % (wire_sim, frame_bytes * WIRE_US_PER_BYTE, mean - wire_sim,
             latencies[-1] - wire_sim))
    print("  on the chip the new duty starts at the next PWM period: + up to 128 us at 7.8 kHz")
    if args.no_flood:
        return 0
    unlimited = build_firmware(os.path.join(build, "rc-unlimited"), defines="-DSBMB_RC_UNLIMITED")
    rides = (("no HC-05 stream", paths, None), ("stream, HC-05 budget (ours)", paths, STREAM),
             ("stream, no budget (before)", unlimited, STREAM))
    print("HC-05 flood: %.0f s balancing through the firmware (+1 s calibration), 9600 baud back to back"
          % args.flood_s)
    print("  %-30s %8s %9s %9s %9s %13s" % ("", "IMU Hz", "RC sent", "forwarded", "misframed", "overruns"))
    for label, built, stream in rides:
        r = flood_ride(built["harness"], built["bridge"], args.flood_s, stream)
        print("  %-30s %8.1f %9d %9d %9d %6d / %4d   %s"
              % (label, r["imu_hz"], r["rc_sent"], r["rc_forwarded"],
                 r["rc_misframed"], r["overruns"], r["steps"], r["reason"]))
    print("  physical limit: 100 IMU frames/s (the firmware's rate), 0 overruns; the budget forwards at most "
          "3 bytes at once and 50/s, and none while the line never goes idle")
    return 0

"""`sbmb bench latency`: the sample-to-actuation latency of the simulated Pi, part by part, before -> after,
and what it does to the closed loop.

Parts (sbmb.sim.timing, the configuration's [timing]; the chip's settings are the shipped Pi board's
[imu]): the sample hold (how old the sample a read returns is: the FIFO's mean, or the newest at the
chip's rate, half a period on average), the gyro DLPF's group delay (the register map's), the bus
after the sample (the transfers between it and the computation), the computation, and the actuation
(the L293D's PWM register takes the duty at the next period start: half a period on average, plus any
configured delay). Beside their sum: `sbmb sim`'s measured mean (hardware.latency_ms.mean; the
simulated PWM's phase is fixed, so the write may catch a period start sooner than the average) and
the gyro noise one read carries (the noise density over the read's noise band).

Candidates (what the MPU-9250 and the Pi allow), each in the closed loop of `sbmb sim` (lqr-fast from
3 deg, the default push, noisy sensors, seed 0): max lean, RMS wheel voltage. Before and after, in one
run: `sbmb envelope`'s figures, the push margin (sbmb bench robust's), `sbmb bench robust`'s worst
case for lqr-fast over its grid and corner, and how long the thesis PID holds from 3 and 5 deg.
"""

import json
import logging
import math
import sys

from sbmb.control.gain_design import design_gains
from sbmb.commands.arguments import add_jobs
from sbmb.params import load_params
from sbmb.sim.envelope import arm_anywhere, envelope
from sbmb.sim.scenario import Scenario, simulate
from sbmb.sim.timing import Timing

NAME = "latency"
HELP = ("sample-to-actuation latency per part before -> after; envelope, push margin, robust worst case, PID "
        "hold")

BEFORE = {"imu_read": "fifo", "imu_dlpf_hz": 184, "imu_sample_rate_hz": 200.0}  # the FIFO mean of two samples
CANDIDATES = (
    ("before: FIFO mean of 2 at 200 Hz, DLPF 184 Hz", BEFORE),
    ("FIFO mean of 10 at 1 kHz, DLPF 184 Hz",
     {"imu_read": "fifo", "imu_dlpf_hz": 184, "imu_sample_rate_hz": 1000.0}),
    ("newest at 1 kHz, DLPF 184 Hz",
     {"imu_read": "newest", "imu_dlpf_hz": 184, "imu_sample_rate_hz": 1000.0}),
    ("newest at 1 kHz, DLPF 92 Hz", {"imu_read": "newest", "imu_dlpf_hz": 92, "imu_sample_rate_hz": 1000.0}),
    ("newest at 8 kHz, DLPF 250 Hz",
     {"imu_read": "newest", "imu_dlpf_hz": 250, "imu_sample_rate_hz": 8000.0}),
)
PID_LEANS_DEG = (3.0, 5.0)


def with_timing(params, timing):
    return params.replace(**{"timing__" + k: v for k, v in timing.items()})


def parts_ms(params):
    """{part: ms} of the mean sample-to-actuation latency as [timing] says, and the read's gyro noise."""
    t = Timing(params)
    n = t.samples_per_read(params)
    p = t.sample_period_s
    hold = 0.5 * p if t.newest else p * (n / 2.0)  # a random phase: half a period; the FIFO: its mean's age
    pwm_s = 1.0 / params.actuator.pwm_frequency_hz
    bus_us = t.imu_read_us(n) - t.before_sample_us()
    gyro_band, _ = t.noise_bands_hz(params)
    return {"sample_hold": 1e3 * hold, "dlpf": 1e3 * t.gyro_delay_s, "bus": 1e-3 * bus_us,
            "compute": 1e-3 * t.compute_us, "actuation": 1e3 * (0.5 * pwm_s + t.actuation_delay_s),
            "gyro_noise_dps": params.sensor_model.gyro_noise_dps_per_rt_hz * math.sqrt(gyro_band)}


def closed_loop(params, seed=0):
    m = simulate(params, Scenario(seed=seed)).metrics
    return {"latency_ms": m["hardware"]["latency_ms"]["mean"], "max_abs_lean_deg": m["max_abs_lean_deg"],
            "rms_voltage_v": m["rms_voltage_v"], "recovered": m["recovered"]}


def pid_hold_s(params, lean_deg, duration_s, seeds):
    """How long the thesis PID holds from lean_deg (noisy sensors), per seed [s]."""
    belief = arm_anywhere(params)
    held = []
    for seed in range(seeds):
        m = simulate(belief, Scenario(controller="pid", lean_deg=lean_deg, duration_s=duration_s, seed=seed,
                                      push_torque_n_m=0.0)).metrics
        held.append(m["simulated_s"] if m["stop_reason"].startswith("fell") else duration_s)
    return held


def full(params, args):
    """Envelope, push margin, robust worst case (lqr-fast) and PID hold times of one configuration."""
    from benchmarks import robust

    gains = design_gains(params)
    e = envelope(params, "lqr-fast", args.hold, args.tolerance, 0, jobs=args.jobs)
    push = robust.push_margin_n_m(params, "lqr-fast", gains, params)
    _, (worst_label, worst_deg) = robust.worst_case(params, gains, "lqr-fast", params, args.hold,
                                                    args.tolerance, robust.corner(params), jobs=args.jobs)
    pid = {"%g" % lean: pid_hold_s(params, lean, args.pid_s, args.seeds) for lean in PID_LEANS_DEG}
    return {"envelope": e, "push_margin_n_m": push,
            "robust_worst": {"case": worst_label, "envelope_deg": worst_deg}, "pid_hold_s": pid}


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the shipped bike)")
    parser.add_argument("--hold", type=float, default=20.0, metavar="S",
                        help="envelope hold time [s] (default 20)")
    parser.add_argument("--tolerance", type=float, default=0.05, metavar="DEG",
                        help="bisection tolerance (default 0.05)")
    parser.add_argument("--pid-s", type=float, default=20.0, metavar="S",
                        help="PID run length [s] (default 20)")
    parser.add_argument("--seeds", type=int, default=3, metavar="N", help="PID runs per lean (default 3)")
    parser.add_argument("--no-full", action="store_true",
                        help="only the parts and the candidates' closed loop")
    parser.add_argument("--json", action="store_true",
                        help="print the figures as JSON (the tables on stderr)")
    add_jobs(parser)


def run(args):
    logging.getLogger("sbmb.supervisor").setLevel(logging.ERROR)
    shipped = load_params(args.config)
    out = sys.stderr if args.json else sys.stdout
    after_timing = {k: getattr(shipped.timing, k) for k in BEFORE}
    configs = {"before": with_timing(shipped, BEFORE), "after": shipped}
    result = {"after_timing": after_timing, "parts_ms": {}, "candidates": []}
    for name, p in configs.items():
        result["parts_ms"][name] = parts_ms(p)
        result["parts_ms"][name]["sum"] = sum(v for k, v in result["parts_ms"][name].items()
                                              if k != "gyro_noise_dps")
    print("sbmb bench latency: sample to actuation [ms] per part, before -> after (shipped: %s)"
          % ", ".join("%s = %s" % kv for kv in after_timing.items()), file=out)
    b, a = result["parts_ms"]["before"], result["parts_ms"]["after"]
    for part in ("sample_hold", "dlpf", "bus", "compute", "actuation", "sum", "gyro_noise_dps"):
        print("  %-16s %7.3f -> %7.3f" % (part, b[part], a[part]), file=out)
    print("\ncandidates in the closed loop (sbmb sim, lqr-fast, noisy sensors, seed 0):", file=out)
    print("  %-48s %9s %9s %10s %9s %8s"
          % ("chip and read", "sum ms", "sim ms", "noise dps", "max lean", "rms V"), file=out)
    for label, timing in CANDIDATES:
        p = with_timing(shipped, timing)
        row = dict(closed_loop(p), label=label, timing=timing, parts_ms=parts_ms(p))
        row["sum_ms"] = sum(v for k, v in row["parts_ms"].items() if k != "gyro_noise_dps")
        result["candidates"].append(row)
        print("  %-48s %9.2f %9.2f %10.3f %8.3f° %8.3f"
              % (label, row["sum_ms"], row["latency_ms"], row["parts_ms"]["gyro_noise_dps"],
                 row["max_abs_lean_deg"], row["rms_voltage_v"]), file=out)
    if not args.no_full:
        for name, p in configs.items():
            result[name] = full(p, args)
        print("\nbefore -> after (lqr-fast; hold %.0f s, tolerance %.2f deg):" % (args.hold, args.tolerance),
              file=out)
        rows = (("sample to actuation (sim mean) [ms]", lambda r: r["envelope"]["latency_ms"]["mean"]),
                ("physical limit [deg]", lambda r: r["envelope"]["physical_limit_deg"]),
                ("envelope, noisy sensors [deg]", lambda r: r["envelope"]["max_lean_noisy_deg"]),
                ("envelope, ideal sensors [deg]", lambda r: r["envelope"]["max_lean_deg"]),
                ("steady lean [deg]", lambda r: r["envelope"]["steady_lean_noisy_deg"]),
                ("push margin [N m]", lambda r: r["push_margin_n_m"]),
                ("robust worst case [deg]", lambda r: r["robust_worst"]["envelope_deg"]))
        for label, get in rows:
            print("  %-40s %8.3f -> %8.3f" % (label, get(result["before"]), get(result["after"])), file=out)
        print("  %-40s %8s -> %s" % ("robust worst case is", result["before"]["robust_worst"]["case"],
                                     result["after"]["robust_worst"]["case"]), file=out)
        for lean in PID_LEANS_DEG:
            key = "%g" % lean
            print("  PID holds from %g deg [s, %d seeds, of %g]: %s -> %s" % (
                lean, args.seeds, args.pid_s,
                " ".join("%.2f" % s for s in result["before"]["pid_hold_s"][key]),
                " ".join("%.2f" % s for s in result["after"]["pid_hold_s"][key])), file=out)
    if args.json:
        print(json.dumps(result, indent=1))
    return 0

"""`sbmb bench NAME`: benchmarks that print our figures beside the peers' and the physical limits.

The benchmarks live in a source checkout (benchmarks/ beside src/, also `python -m benchmarks NAME`),
not in the installed package; each module is imported only when it runs (sbmb.commands.loader)."""

import os
import sys

# src/sbmb/commands/bench.py -> the checkout, when this runs from one
CHECKOUT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
if os.path.isdir(os.path.join(CHECKOUT, "benchmarks")) and CHECKOUT not in sys.path:
    sys.path.append(CHECKOUT)

SUBCOMMAND_KEY = "_bench"
SUBCOMMANDS = {
    "sim_speed": ("benchmarks.sim_speed", "simulation speed, x real time in CPU time: sbmb sim (configured, "
                  "idealized), sbmb ride; each part's share"),
    "control": ("benchmarks.control", "controllers' recovery envelope, settling and steady lean vs the "
                "physical limit and the thesis"),
    "imu_read": ("benchmarks.imu_read", "microseconds per MPU-9250 read + conversion over the emulated bus, "
                 "beside the I2C wire time"),
    "calibration": ("benchmarks.calibration", "ellipsoid fits vs scipy least_squares and the truth; norm "
                    "spreads; compass heading on a ride"),
    "fusion": ("benchmarks.fusion",
               "orientation estimators vs vqf, imufusion, ahrs, filterpy on synthetic data and BROAD"),
    "bridge_latency": ("benchmarks.bridge_latency", "bridge firmware in simavr: flash/RAM use and "
                       "command-to-PWM latency (simulated time)"),
    "ride": ("benchmarks.ride", "riding controllers on figure-8 and slalom rides: stays up, wheel speed and "
             "voltage, speed estimate"),
    "identify": ("benchmarks.identify", "sbmb identify on perturbed bikes against the truth; identified vs "
                 "nominal gains on the true plant vs its physical limit"),
    "robust": ("benchmarks.robust",
               "envelope and stability of each controller across a grid of model mismatches; the worst case"),
    "actuator": ("benchmarks.actuator",
                 "the simulated L293D, PWM and battery beside the datasheet and a PWM-edge simulation"),
    "faults": ("benchmarks.faults", "the full fault-injection campaign: time to motor off per fault"),
    "loop": ("benchmarks.loop", "the balancing step on the real clock beside a bare sleep loop and a "
             "spin-tail loop: wake-up lateness"),
    "log": ("benchmarks.log", "blackbox cost: us per row and kB per minute of each log writer beside the "
            "stdlib's; replay reproduction"),
    "rc_fuzz": ("benchmarks.rc_fuzz",
                "random bytes on a held bike's RC link: arms per million bytes beside the app's arm gesture"),
    "bringup": ("benchmarks.bringup", "sbmb bringup on the sim bike wired wrong every way: the step that "
                "finds each fault, its fix, the fixed file passing"),
    "latency": ("benchmarks.latency", "sample-to-actuation latency per part before -> after; envelope, push "
                "margin, robust worst case, PID hold"),
    "live": ("benchmarks.live", "the live view's cost: loop lateness with and without the page, link "
             "bytes/s, server CPU, parameter round trip"),
}


def add_arguments(parser):
    """The benchmarks themselves are sub-commands (SUBCOMMANDS), added by the loader."""


def run(args):
    return args._bench(args)

"""`sbmb bench NAME`: benchmarks that print our figures beside the peers' and the physical limits."""

import importlib

NAME = "bench"
HELP = "run a benchmark and print our figures beside the peers' (as ratios)"

BENCH_MODULES = (
    "sbmb.bench.sim_speed",
    "sbmb.bench.control",
    "sbmb.bench.imu_read",
    "sbmb.bench.calibration",
    "sbmb.bench.fusion",
)


def add_arguments(parser):
    sub = parser.add_subparsers(dest="bench", metavar="BENCH", required=True)
    for name in BENCH_MODULES:
        module = importlib.import_module(name)
        cmd = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(cmd)
        cmd.set_defaults(_bench=module.run)


def run(args):
    return args._bench(args)

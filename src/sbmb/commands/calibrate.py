"""`sbmb calibrate gyro|accel|mag`: collect (live, with feedback) or read a log, fit, save, report."""

import json
import sys

import numpy as np

from sbmb.boards import imu_identity, load_board_config
from sbmb.calibration import calfile
from sbmb.calibration.collect import AccelCollector, GyroCollector, MagCollector, collect
from sbmb.errors import UserError
from sbmb.params import load_params


LIVE_LIMIT_S = {"gyro": 30.0, "accel": 600.0, "mag": 300.0}
SIM_FACTORY = "sbmb.sim.board:open_sim_board"  # a simulated board: the IMU carried through a motion script
G0_M_S2 = 9.80665  # the unit of the accelerometer's full scale


def add_arguments(parser):
    parser.add_argument("sensor", choices=("gyro", "accel", "mag"), help="what to calibrate")
    parser.add_argument("--board", default="sim", help="board to collect from: sim, pi, bridge or a board "
                        "TOML file (default sim: the simulated IMU carried through a motion script, mounted "
                        "as the sim board file's [sim.wiring] says)")
    parser.add_argument("--from", dest="log", metavar="LOG.csv",
                        help="fit a recorded log instead of collecting")
    parser.add_argument("--out", default="calibration.json",
                        help="calibration file to update (default %(default)s)")
    parser.add_argument("--json", action="store_true", help="print the fitted parameters and quality as JSON")
    parser.add_argument("--plot", metavar="PNG", help="draw raw vs calibrated values (XY plane and 3-D)")
    parser.add_argument("--kind", choices=("hard_iron", "diagonal", "full", "auto"),
                        help="fit kind (accel default full, mag default auto)")
    parser.add_argument("--config",
                        help="bike configuration TOML (gravity, IMU ranges; the sim's sensor model)")
    parser.add_argument("--demo-distortion", action="store_true",
                        help="sim only: apply sbmb.sim.calibration_motion.DEMO_DISTORTION to the simulated "
                        "IMU")
    parser.add_argument("--sensor-id",
                        help="identity stored in the file (default: the board's name + ':MPU-9250')")


def _collector(sensor, kind, params):
    if sensor == "gyro":
        return GyroCollector()
    if sensor == "accel":
        return AccelCollector(kind=kind or "full", gravity_m_s2=params.bike.g_m_s2,
                              full_scale_m_s2=params.imu.accel_full_scale_g * G0_M_S2)
    return MagCollector(kind=kind or "auto")


class ProgressBar:
    """One status line on stderr: a bar, the percentage and the advice; redrawn when they change."""

    def __init__(self, stream=None, width=30):
        self.stream = stream or sys.stderr  # looked up now: sys.stderr may have been replaced since import
        self.width = width
        self.tty = self.stream.isatty()
        self._last = None

    def update(self, collector):
        percent = int(100 * collector.progress())
        advice = collector.advice()
        shown = (percent if self.tty else percent // 10, advice)
        if shown == self._last:
            return
        self._last = shown
        filled = self.width * percent // 100
        line = "[%s%s] %3d%%  %s" % ("#" * filled, "-" * (self.width - filled), percent, advice)
        self.stream.write(("\r%-100s" % line) if self.tty else line + "\n")
        self.stream.flush()

    def finish(self):
        if self.tty and self._last is not None:
            self.stream.write("\n")
            self.stream.flush()


def _collect_live(args, params, collector):
    bar = ProgressBar()
    from sbmb.boards import open_board

    try:
        if load_board_config(args.board)["factory"] == SIM_FACTORY:
            from sbmb.sim.calibration_motion import scripted_imu

            sim = open_board(args.board, params=params)  # its IMU as mounted and as its board file says
            imu, clock, rate_hz, duration_s = scripted_imu(params, args.sensor, model=sim.imu_model)
            collect(imu, clock, collector, rate_hz, duration_s + 1.0, bar.update)
        else:
            board = open_board(args.board, imu_only=True)
            try:
                collect(board.imu, board.clock, collector, params.loop.rate_hz, LIVE_LIMIT_S[args.sensor],
                        bar.update)
            finally:
                board.close()
    finally:
        bar.finish()


def _report(sensor, result, out_path):
    """(JSON-ready dict with the issue's names, human-readable summary lines)."""
    q = result.quality
    if sensor == "gyro":
        report = {"sensor": sensor, "bias": [float(v) for v in result.bias], "quality": q}
        lines = ["gyro bias [deg/s]: %s" % _vec(np.degrees(result.bias), "%.4f"),
                 "still for %.1f s (%d samples): turned %.3f deg, tilted %.3f deg"
                 % (q["duration_s"], q["samples"], q["turned_deg"], q["tilted_deg"])]
    elif sensor == "accel":
        report = {"sensor": sensor, "kind": result.kind, "B": [float(v) for v in result.bias],
                  "M": [[float(v) for v in row] for row in result.matrix], "quality": q}
        lines = ["accelerometer (%s fit, %d poses): a = M (raw - B)" % (result.kind, q["points"]),
                 "B [m/s^2]: %s" % _vec(result.bias, "%.5f")]
        lines += ["M: " + _vec(row, "%.6f") for row in result.matrix]
    else:
        report = {"sensor": sensor, "kind": result.kind,
                  "A": [[float(v) for v in row] for row in result.soft_iron],
                  "b": [float(v) for v in result.hard_iron], "field_strength_ut": result.field_strength_ut,
                  "quality": q}
        lines = ["magnetometer (%s fit, %d points): m = A (raw - b)" % (result.kind, q["points"]),
                 "b [uT]: %s   field strength %.3f uT"
                 % (_vec(result.hard_iron, "%.4f"), result.field_strength_ut)]
        lines += ["A: " + _vec(row, "%.6f") for row in result.soft_iron]
    if sensor != "gyro":
        lines.append("norm spread %.3f %% -> %.3f %%, residual RMS %.4g, coverage %.0f %%, condition number "
                     "%.3g" % (q["norm_spread_before_pct"], q["norm_spread_after_pct"], q["residual_rms"],
                               q["coverage_pct"], q["condition_number"]))
    report["file"] = out_path
    lines.append("saved to %s" % out_path)
    return report, lines


def _vec(values, fmt):
    return "(" + ", ".join(fmt % v for v in values) + ")"


def _plot(args, collector, result):
    from sbmb.calibration import plot

    if args.sensor == "gyro":
        plot.plot_gyro(args.plot, collector.t, collector.gyr, result.bias)
        return
    raw = np.array(collector.detector.poses if args.sensor == "accel" else collector.points)
    title, unit = ("Accelerometer", "m/s^2") if args.sensor == "accel" else ("Magnetometer", "uT")
    plot.plot_ellipsoid(args.plot, raw, result.calibrate(raw), title, unit)


def run(args):
    if args.demo_distortion and (args.log or load_board_config(args.board)["factory"] != SIM_FACTORY):
        raise UserError("--demo-distortion only applies to the live simulated board (--board sim without "
                        "--from)")
    if args.kind and args.sensor == "gyro":
        raise UserError("--kind applies to accel and mag, not to the gyro")
    params = load_params(args.config)
    if args.demo_distortion:
        from sbmb.sim.calibration_motion import DEMO_DISTORTION

        params = params.replace(**DEMO_DISTORTION)
    collector = _collector(args.sensor, args.kind, params)
    if args.log:
        from sbmb.core.messages import ImuSample
        from sbmb.imu_csv import read_imu_csv

        for t, gyr, acc, mag, _ in read_imu_csv(args.log, need_mag=args.sensor == "mag"):
            collector.add(ImuSample(t, gyr, acc, mag))
    else:
        _collect_live(args, params, collector)
    result = collector.fit()
    sensor_id = args.sensor_id or imu_identity(args.board)
    date = calfile.utc_now()
    section = {"gyro": calfile.gyro_section, "accel": calfile.accel_section,
               "mag": calfile.mag_section}[args.sensor]
    calfile.save_section(args.out, sensor_id, args.sensor, section(result, date))
    report, lines = _report(args.sensor, result, args.out)
    if args.plot:
        _plot(args, collector, result)
        lines.append("plot: %s" % args.plot)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print("\n".join(lines))
    return 0

"""`sbmb bench actuator`: the simulated H-bridge, PWM and battery beside their references.

- The L293D's output drop against current, beside the datasheet's points (typ and max at 0.6 A).
- What the PWM does to the motor: the mean current and terminal voltage of a stalled and of a turning
  motor against the duty for each PWM generator, from the averaged model, beside the PWM-edge
  simulation (sbmb.sim.pwm_edges) as a ratio, and beside the naive duty x supply.
- The battery's voltage under load at three states of charge.
- What a driver evaluation costs (us per call), the L293D beside the ideal driver.
`--json`: the figures as JSON on stdout, the tables on stderr.
"""

import time

from sbmb.control.actuator_model import DATASHEET_CURRENT_A, nano_frequencies_hz
from sbmb.control.plant_constants import PlantConstants
from sbmb.params import load_params
from sbmb.sim.actuators import motor_drivers
from sbmb.sim.battery import make_supply
from sbmb.sim.hardware import ideal_actuator
from sbmb.sim.pwm_edges import edge_mean_current
from benchmarks.output import tables_or_json

DATASHEET = (("source (high side)", 1.4, 1.8), ("sink (low side)", 1.2, 1.8), ("clamp diode", 1.3, None))
GENERATORS = (("nano-phase-correct", nano_frequencies_hz("nano-phase-correct")[3], "analogWrite D3/D9-11"),
              ("pi-hardware", 1000.0, "pi.toml"),
              ("nano-fast", nano_frequencies_hz("nano-fast")[3], "analogWrite D5/D6"),
              ("nano-fast", nano_frequencies_hz("nano-fast")[1], "bridge firmware"))
DUTIES = (0.1, 0.2, 0.4, 0.6, 0.8)


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the shipped bike)")
    parser.add_argument("--supply", type=float, default=7.4, metavar="V",
                        help="supply voltage for the PWM table (default 7.4)")
    parser.add_argument("--back-emf", type=float, default=2.0, metavar="V",
                        help="back-EMF of the turning motor in the PWM table (default 2.0 V: about 1/3 of "
                        "no-load speed)")
    parser.add_argument("--json", action="store_true", help="the figures as JSON on stdout (the tables go to "
                        "stderr)")


def _channel(params, **changes):
    p = params.replace(**{"actuator__" + k: v for k, v in changes.items()}) if changes else params
    wheel, _ = motor_drivers(p)
    return wheel


def _mean(wheel, duty, supply_v, back_emf_v, r_ohm):
    wheel.generator.duty = lambda pwm: duty
    wheel.command(1)
    wheel.advance(wheel.actuation_time_s() - wheel.t_s)
    source_v, series_ohm = wheel.output(0.0, supply_v, back_emf_v)
    return (source_v - back_emf_v) / (r_ohm + series_ohm), wheel.applied_voltage_v


def run(args):
    return tables_or_json(args, _run, args)


def _run(args):
    """Prints the tables; returns their figures."""
    params = load_params(args.config)
    if params.actuator.driver != "l293d":
        params = params.replace(actuator__driver="l293d")
    c = PlantConstants(params)
    chip = _channel(params).chip
    print("sbmb bench actuator: the L293D model of %s; motor R %.3f ohm, L %.1f mH (L/R %.2f ms)"
          % (params.source, c.resistance_ohm, 1e3 * c.inductance_h, 1e3 * c.inductance_h / c.resistance_ohm))
    figures = {"config": params.source, "supply_v": args.supply, "back_emf_v": args.back_emf,
               "resistance_ohm": c.resistance_ohm, "inductance_h": c.inductance_h, "drops": [], "pwm": {},
               "battery": [], "cost_us": {}}
    print("\noutput drop [V] against current (datasheet: typical / maximum at %.1f A)" % DATASHEET_CURRENT_A)
    print("%-20s %s %18s" % ("", " ".join("%7.1f A" % i for i in (0.1, 0.3, 0.6, 0.9, 1.2)), "datasheet"))
    for (name, typ, worst), fn in zip(DATASHEET,
                                      (chip.high_side_drop_v, chip.low_side_drop_v, chip.clamp_diode_v)):
        print("%-20s %s %10.1f / %s  (model at 0.6 A / typ %.3f)" % (
            name, " ".join("%9.2f" % fn(i) for i in (0.1, 0.3, 0.6, 0.9, 1.2)), typ,
            "-" if worst is None else "%.1f" % worst, fn(DATASHEET_CURRENT_A) / typ))
        figures["drops"].append({"name": name, "datasheet_typ_v": typ, "datasheet_max_v": worst,
                                 "drop_v": {"%g" % i: fn(i) for i in (0.1, 0.3, 0.6, 0.9, 1.2)}})
    print("  per channel: %.1f A continuous, %.1f A peak; junction %.0f C/W, shutdown %.0f C, back on at "
          "%.0f C"
          % (chip.continuous_a, chip.peak_a, chip.thermal_resistance_c_per_w, chip.shutdown_temp_c,
             chip.recovery_temp_c))

    for decay in ("fast", "slow"):
        print("\nPWM, %s decay: mean current [mA], mean terminal voltage [V] and model / edges at %.1f V "
              "supply; beside an ideal driver: (duty x supply - back-EMF) / R" % (decay, args.supply))
        print("%-38s %-9s %s"
              % ("generator", "motor", " ".join("%17s" % ("duty %.0f %%" % (100 * d)) for d in DUTIES)))
        rows = figures["pwm"][decay] = []
        for kind, hz, where in GENERATORS:
            for label, emf in (("stalled", 0.0), ("turning", args.back_emf)):
                cells = []
                row = {"generator": kind, "hz": hz, "where": where, "motor": label, "duties": []}
                rows.append(row)
                for d in DUTIES:
                    wheel = _channel(params, pwm_generator=kind, pwm_frequency_hz=hz, decay=decay)
                    model, volts = _mean(wheel, d, args.supply, emf, c.resistance_ohm)
                    edge = edge_mean_current(chip, d, hz, emf, args.supply, c.resistance_ohm, c.inductance_h,
                                             decay)
                    cells.append("%5.0f %5.2fV %4s"
                                 % (1e3 * model, volts, "%.2f" % (model / edge) if edge > 1e-4 else "-"))
                    row["duties"].append({"duty": d, "current_ma": 1e3 * model, "volts": volts,
                                          "model_over_edges": model / edge if edge > 1e-4 else None})
                print("%-38s %-9s %s"
                      % ("%s %.1f Hz (%s)" % (kind, hz, where), label, " ".join("%17s" % x for x in cells)))
        for label, emf in (("stalled", 0.0), ("turning", args.back_emf)):
            cells = ["%5.0f %5.2fV"
                     % (1e3 * (d * args.supply - emf) / c.resistance_ohm, d * args.supply) for d in DUTIES]
            rows.append({"generator": "ideal driver", "hz": None, "where": None, "motor": label, "duties": [
                {"duty": d, "current_ma": 1e3 * (d * args.supply - emf) / c.resistance_ohm,
                 "volts": d * args.supply, "model_over_edges": None} for d in DUTIES]})
            print("%-38s %-9s %s" % ("ideal driver", label, " ".join("%17s" % x for x in cells)))

    print("\nbattery [V] under the drivers' current (and the electronics' %.1f W) (%s)"
          % (params.battery.load_w, params.battery.model))
    print("%-22s %s" % ("state of charge", " ".join("%8.1f A" % i for i in (0.0, 0.3, 0.6, 1.0))))
    for soc in (0.05, 0.5, 1.0):
        pack = make_supply(params.replace(battery__state_of_charge=soc))
        figures["battery"].append({"state_of_charge": soc, "voltage_v": {
            "%g" % i: pack.voltage_v(i) for i in (0.0, 0.3, 0.6, 1.0)}})
        print("%-22s %s" % ("%.0f %%" % (100 * soc),
                            " ".join("%10.3f" % pack.voltage_v(i) for i in (0.0, 0.3, 0.6, 1.0))))

    print("\ncost of one driver evaluation [us] (this machine)")
    for name, p in (("l293d", params), ("ideal", ideal_actuator(params))):
        wheel, _ = motor_drivers(p)
        wheel.command(100)
        wheel.advance(0.002)
        n = 20000
        t0 = time.perf_counter()
        for k in range(n):
            wheel.output(0.1, 7.4, 1.0 + 1e-6 * k)
        figures["cost_us"][name] = 1e6 * (time.perf_counter() - t0) / n
        print("%-8s %8.2f" % (name, figures["cost_us"][name]))
    ratios = [cell["model_over_edges"] for rows in figures["pwm"].values() for row in rows
              for cell in row["duties"] if cell["model_over_edges"] is not None]
    figures["model_over_edges"] = {"min": min(ratios), "max": max(ratios)}
    return figures

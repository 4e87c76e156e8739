"""`sbmb bench identify`: `sbmb identify` on bikes that differ from the believed shipped one (the
simulated truth, behind the shipped hardware: L293D, battery, the IMU's delays), scored against the truth;
then the gains designed on the identified model and the nominal gains, each on the true plant, beside its
physical limit.

The bikes (`--bikes`): `check` (default: the five CHECK bikes of benchmarks.identify_bikes, which the
experiments and the fit were never tuned on), `tune` (the TUNING bikes they were tuned on), `named`
(NAMED: one change each: inertias, centre of mass, the datasheet's stronger motor, friction, several), or
names of either. Each bike runs the default experiments once, on a board with a wheel encoder: the held
wheel, balancing (PRBS, the sweep off upright, the chirp for the cross-validation), the drops with the
wheel free and tied. The cases (CASES) fit those records: with the encoder and the motor's terminal
voltage measured; without the encoder (the held wheel's record and the encoder's counts left out: what
`sbmb identify --board sim` without `--encoder` sees) with the terminal voltage measured, and with the
Pi's input (the PWM through the believed L293D and battery models). For each case every entry of A and B
(the letters a..f) identified / true, and whether its interval (the estimate +- 3 standard deviations)
holds the truth; targets: a within 2 %, the lean row's input gain e (B2) within 3 %, the wheel row's d
(A33) and f (B3) within 10 %, or not identified with an interval that holds the truth. Then the envelope
of lqr-fast and lqr-encoder on the true plant with the gains designed on the encoder case's bike file and
with the nominal ones, as ratios to `dynamic_limit_deg(truth)` (target >= 0.98). `--no-driver-model`:
every controller (in the experiments and the envelopes) believes an ideal driver and a frictionless motor
(sim.hardware.without_driver_model); the fits keep the believed bike file.
"""

import copy
import os
import tempfile

from benchmarks.identify_bikes import CHECK, TUNING, hidden_bike
from sbmb.commands.arguments import add_jobs
from sbmb.control.gain_design import design_gains, gains_for
from sbmb.control.plant_constants import PlantConstants
from sbmb.errors import UserError
from sbmb.identify.bikefile import write_identified
from sbmb.identify.experiments import CAUGHT, COMPLETE, DROPS, SWEEP_DEG, SWEEP_S, identify_experiments
from sbmb.identify.model import groups_from_constants, letters
from sbmb.identify.session import ENTRIES, INTERVAL_SIGMAS, identify, interval, run_experiments
from sbmb.params import load_params
from sbmb.sim.hardware import without_driver_model
from sbmb.sim.parallel import Usage, each

# name -> changes of the believed bike that make the truth
NAMED = {
    "inertia": {"bike__i2_kg_m2": 1.3 * 46.263e-4, "bike__i3_kg_m2": 1.3 * 0.004},
    "centre of mass": {"bike__l1_m": 1.3 * 0.03},
    "motor": {"motor__torque_constant_from": "stall_torque", "motor__resistance_ohm": 8.0},
    "friction": {"motor__viscous_friction_n_m_s": 5 * 1.07e-5, "motor__static_friction_n_m": 2 * 1.53e-3},
    "all": {"bike__l1_m": 0.036, "bike__i3_kg_m2": 0.0048, "motor__resistance_ohm": 7.5,
            "motor__viscous_friction_n_m_s": 3 * 1.07e-5},
}
SETS = {"check": CHECK, "tune": TUNING, "named": tuple(NAMED)}
CASES = (("measured", True), ("measured", False), ("model", False))  # (input, encoder)
CASE_TITLES = {"encoder": "encoder, measured input", "no_encoder": "no encoder, measured input",
               "pi": "no encoder, the Pi's input (model)"}
TARGETS = {"a": 0.02, "e": 0.03, "d": 0.10, "f": 0.10}
ENVELOPE_TARGET = 0.98
ENVELOPE_CONTROLLERS = ("lqr-fast", "lqr-encoder")


def add_arguments(parser):
    parser.add_argument("--bikes", default="check",
                        help="comma-separated bikes or sets: check (default: %s), tune (%s), named (%s)"
                             % (", ".join(CHECK), ", ".join(TUNING), ", ".join(NAMED)))
    parser.add_argument("--hold", type=float, default=20.0, metavar="S",
                        help="envelope hold time [s] (default 20)")
    parser.add_argument("--tolerance", type=float, default=0.01, metavar="DEG",
                        help="envelope bisection tolerance [deg]")
    parser.add_argument("--no-envelope", action="store_true", help="identification only")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="sensor-noise seed of the experiments")
    parser.add_argument("--json", action="store_true",
                        help="print the figures as JSON (bikes; rows: each bike's "
                        "entries of A and B per case; summary per case)")
    parser.add_argument("--no-driver-model", action="store_true",
                        help="the controllers believe an ideal driver and a frictionless motor (the design "
                        "model without the L293D and friction)")
    add_jobs(parser)


def bike_names(text):
    """The bikes a --bikes value names, sets expanded, in order."""
    names = []
    for item in (n.strip() for n in text.split(",")):
        if not item:
            continue
        for name in SETS.get(item, (item,)):
            if name not in NAMED and name not in TUNING + CHECK:
                raise UserError("unknown bike %r (known: the sets %s, or %s)"
                                % (name, ", ".join(SETS), ", ".join(TUNING + CHECK + tuple(NAMED))))
            if name not in names:
                names.append(name)
    return names


def true_changes(believed, name):
    return NAMED[name] if name in NAMED else hidden_bike(believed, name)


def identified_params(believed, ident):
    """The identified bike as `sbmb identify` writes it (IDENTIFIED.toml), read back."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "identified.toml")
        write_identified(path, believed, ident.groups, [])
        return load_params(path)


def without_encoder(records):
    """What the same experiments give a board without the encoder: no held wheel, no counts."""
    out = []
    for record in records:
        if record.kind == "wheel":
            continue
        record = copy.copy(record)
        record.encoder_rad = None
        out.append(record)
    return out


def verdict(letter, ratio, holds, identified):
    """"ok": an identified entry within its target (TARGETS) whose interval holds the truth; "out": within
    its target, the truth outside the interval; "ni": not identified, the truth inside its interval;
    "MISS": a target missed, or a not-identified interval without the truth."""
    if not identified:
        return "ni" if holds else "MISS"
    if letter in TARGETS and abs(ratio - 1.0) > TARGETS[letter]:
        return "MISS"
    return "ok" if holds else "out"


def case_key(source, encoder):
    return "encoder" if encoder else ("no_encoder" if source == "measured" else "pi")


def entries(idents, true_letters):
    """One row per entry of A and B: its truth and, per case (case_key), the identified value, its error
    [%], interval, whether identified, and the verdict."""
    rows = []
    for entry, k in ENTRIES.items():
        row = {"entry": entry, "letter": k, "true": true_letters[k]}
        for (source, encoder), ident in idents.items():
            value, std = ident.letters[k], ident.std_letters[k]
            low, high = interval(value, std)
            ratio, holds = value / true_letters[k], low <= true_letters[k] <= high
            row[case_key(source, encoder)] = {
                "value": value, "error_pct": 100.0 * (ratio - 1.0), "low": low, "high": high,
                "half_width_pct": 100.0 * (high - low) / 2.0 / abs(true_letters[k]),
                "identified": ident.letter_identified[k],
                "verdict": verdict(k, ratio, holds, ident.letter_identified[k])}
        rows.append(row)
    return rows


def case_notes(idents):
    """Per case: the delays, the fit's and the cross-validation's gyro RMS, the groups not identified."""
    out = {}
    for (source, encoder), ident in idents.items():
        v = ident.validation
        out[case_key(source, encoder)] = {
            "input": source, "encoder": encoder, "delays_ms": {k: 1e3 * d for k, d in ident.delays.items()},
            "fit_gyro_rms_rad_s": ident.fit_rms["gyro"],
            "cross_validation_gyro_rad_s": None if v is None else v["identified"]["gyro"],
            "believed_cross_validation_gyro_rad_s": None if v is None else v["believed"]["gyro"],
            "not_identified": ident.not_identified}
    return out


def _print_bike(result):
    print("\n%s: %s" % (result["bike"], _changes_text(result["changes"])))
    if result["stopped"]:
        print("  experiments that did not complete: " + "; ".join(result["stopped"]))
    keys = [case_key(*case) for case in CASES]
    print("    %-8s %11s" % ("entry", "true") + "".join("  %-36s" % CASE_TITLES[key] for key in keys))
    print("    %-8s %11s"
          % ("", "") + "".join("  %11s %8s %11s %-4s" % ("identified", "error", "interval", "")
                               for _ in keys))
    for row in result["entries"]:
        cells = ["  %11.5g %+7.2f%% %11s %-4s" % (row[key]["value"], row[key]["error_pct"],
                                                 "+-%.2g%%" % row[key]["half_width_pct"], row[key]["verdict"])
                 for key in keys]
        print("    %-8s %11.5g" % ("%s (%s)" % (row["entry"], row["letter"]), row["true"]) + "".join(cells))
    for key in keys:
        n = result["cases"][key]
        cv = ""
        if n["cross_validation_gyro_rad_s"] is not None:
            cv = ", cross-validation gyro %.4f rad/s (believed model %.4f)" % (
                n["cross_validation_gyro_rad_s"], n["believed_cross_validation_gyro_rad_s"])
        print("    %s: delays in/imu %s ms, fit gyro RMS %.4f rad/s%s%s" % (
            CASE_TITLES[key], "/".join("%.1f" % n["delays_ms"][d] for d in ("input_delay_s", "imu_delay_s")),
            n["fit_gyro_rms_rad_s"], cv, "; not identified: " + ", ".join(n["not_identified"])
            if n["not_identified"] else ""))
    for e in result["envelope"]:
        print("    %-12s envelope on the true plant: identified gains %.3f deg (%.4f of the limit %.3f "
              "deg%s), nominal gains %.3f deg (%.4f)"
              % (e["controller"], e["identified_deg"], e["identified_ratio"],
                 e["limit_deg"], "" if e["identified_ratio"] >= ENVELOPE_TARGET
                 else ", below 0.98", e["nominal_deg"], e["nominal_ratio"]))


def _envelope(believed, identified, truth, hold_s, tol, driver_model=True):
    """[{controller, limit_deg, identified_deg, identified_ratio, nominal_deg, nominal_ratio}]: the
    envelope on the true plant (noisy sensors, steady within 0.3 deg) with the identified and the nominal
    gains."""
    from sbmb.sim.envelope import max_recoverable_lean_deg
    from sbmb.sim.limits import dynamic_limit_deg

    if not driver_model:
        believed, identified = without_driver_model(believed), without_driver_model(identified)
    limit = dynamic_limit_deg(truth)
    out = []
    for controller in ENVELOPE_CONTROLLERS:
        mine = max_recoverable_lean_deg(identified, controller, hold_s, False, tol,
                                        gains=design_gains(identified), plant_params=truth)
        nominal = max_recoverable_lean_deg(believed, controller, hold_s, False, tol,
                                           gains=gains_for(believed), plant_params=truth)
        out.append({"controller": controller, "limit_deg": limit, "identified_deg": mine,
                    "identified_ratio": mine / limit, "nominal_deg": nominal,
                    "nominal_ratio": nominal / limit})
    return out


def summary(results):
    """Per case: how many entries met their target with the truth in the interval (ok), the other
    verdicts' counts, and the largest |error| [%] of each letter over the bikes."""
    out = {}
    for case in CASES:
        key = case_key(*case)
        verdicts = [row[key]["verdict"] for r in results for row in r["entries"]]
        worst = {}
        for r in results:
            for row in r["entries"]:
                worst[row["letter"]] = max(worst.get(row["letter"], 0.0), abs(row[key]["error_pct"]))
        out[key] = {"title": CASE_TITLES[key], "entries": len(verdicts),
                    "verdicts": {v: verdicts.count(v) for v in ("ok", "out", "ni", "MISS")},
                    "worst_error_pct": worst}
    return out


def _changes_text(changes):
    return ", ".join("%s = %.4g" % (k.replace("__", "."), v) if isinstance(v, float) else
                     "%s = %s" % (k.replace("__", "."), v) for k, v in changes.items())


def _bike(name, believed, gains, controller_belief, seed, hold_s, tolerance, envelope, driver_model):
    """One true bike's experiments, the cases' fits scored against its truth and the envelopes (one
    process of the sweep): the result dict `run` prints or puts in the JSON."""
    changes = true_changes(believed, name)
    truth = believed.replace(**changes)
    true_letters = letters(groups_from_constants(PlantConstants(truth)))
    runs = run_experiments("sim", identify_experiments(), controller_belief, gains, plant_params=truth,
                           encoder=True, seed=seed)
    records = [r for _, r, _ in runs if r is not None]
    idents = {}
    for source, encoder in CASES:
        idents[(source, encoder)] = identify(records if encoder else without_encoder(records), believed,
                                             source)
    envelopes = _envelope(believed, identified_params(believed, idents[("measured", True)]), truth, hold_s,
                          tolerance, driver_model) if envelope else []
    return {"bike": name, "changes": changes, "stopped": ["%s: %s" % (e.kind, note) for e, r, note in runs
                                                          if r is None or note not in (COMPLETE, CAUGHT)],
            "entries": entries(idents, true_letters), "cases": case_notes(idents), "envelope": envelopes}


def _bike_task(task):
    return _bike(*task)


def run(args):
    import json

    believed = load_params()
    usage = Usage(args.jobs)
    names = bike_names(args.bikes)
    head = ("sbmb bench identify: believed %s, the true bikes behind its hardware (%s driver, %s supply); "
            "default experiments of sbmb identify, once per bike on a board with a wheel encoder (held wheel "
            "2 x (15 s spin-up + 25 s coast) + validation; balancing 30 s PRBS of 0.5 deg + %g s sweep of %g "
            "deg + 15 s chirp; %d drops with the wheel free, %d tied); seed %d" % (
                believed.source, believed.actuator.driver, believed.battery.model, SWEEP_S, SWEEP_DEG, DROPS,
                DROPS, args.seed))
    targets = ("targets: a within %.0f %%, e (B2) within %.0f %%, d (A33) and f (B3) within %.0f %%, or not "
               "identified (std above 20 %% of the value) with an interval (+-%g std) that holds the truth; "
               "ok: met and the interval holds the truth, out: met but the truth outside the interval, ni: "
               "not identified, the truth inside, MISS: a target missed or a truth outside a not-identified "
               "interval" % (100 * TARGETS["a"], 100 * TARGETS["e"], 100 * TARGETS["d"], INTERVAL_SIGMAS))
    if not args.json:
        print(head)
        print(targets)
    gains = gains_for(believed)
    controller_belief = believed if not args.no_driver_model else without_driver_model(believed)
    if args.no_driver_model and not args.json:
        print("the controllers believe an ideal driver and a frictionless motor (--no-driver-model)")
    tasks = [(name, believed, gains, controller_belief, args.seed, args.hold, args.tolerance,
              not args.no_envelope, not args.no_driver_model) for name in names]
    results = []
    for result in each(_bike_task, tasks, args.jobs):
        results.append(result)
        if not args.json:
            _print_bike(result)
    totals = summary(results)
    if args.json:
        rows = [dict(row, bike=r["bike"]) for r in results for row in r["entries"]]
        print(json.dumps({"description": head, "targets": targets, "interval_sigmas": INTERVAL_SIGMAS,
                          "bikes": results, "rows": rows, "summary": totals}, indent=2))
    else:
        print("\nsummary over %d bikes:" % len(results))
        for key, t in totals.items():
            print("  %-36s %s; largest |error| %s"
                  % (t["title"], ", ".join("%s %d" % kv for kv in t["verdicts"].items()),
                     ", ".join("%s %.2f %%" % kv for kv in t["worst_error_pct"].items())))
    usage.report("sbmb bench identify")
    return 0

"""`sbmb bench robust`: each controller on simulated bikes that differ from the one it was designed for.

The controller believes the configuration (`--config`); the simulated bike is that configuration with
one mismatch at a time (the grid: torque constant from the stall torque instead of the back-EMF,
inertias and centre-of-mass height +-30 %, no or triple friction, an empty or a full battery, 5 or 10 ms
more latency) and with all of them together, each in the direction that lowers the physical limit (the
corner). For each it measures the
recovery envelope (sbmb envelope's criterion, noisy sensors) and whether a small lean settles, keeps
circling upright (a limit cycle) or falls. The worst case over the grid is what the default gains are
chosen for; random combinations of the mismatches, which the choice never saw, score it (`--test`).

Two weight sets side by side: NOMINAL_FAST_LQR_Q (tuned on the idealized bike, before the hardware was
modelled) and the configuration's fast_lqr_q (chosen here, `--tune`). The latency table measures the
envelope on the idealized timing with a pure sample-to-actuation delay of 0, 2, 5 and 10 ms, the
controller believing the actuator it drives. `--no-driver-model`: the controllers believe an ideal driver
and a frictionless motor (sim.hardware.without_driver_model), the simulated bikes stay as they are.
`--json`: the figures as JSON on stdout, the tables on stderr.
"""

import logging
import random

from sbmb.control.gain_design import design_gains
from sbmb.commands.arguments import add_jobs
from sbmb.params import load_params
from sbmb.sim.envelope import arm_anywhere, max_recoverable_lean_deg
from sbmb.sim.hardware import ideal_actuator, ideal_timing, without_driver_model
from sbmb.sim.limits import dynamic_limit_deg
from sbmb.sim.parallel import Usage, run_calls
from sbmb.sim.scenario import Scenario, simulate
from benchmarks.output import tables_or_json

NOMINAL_FAST_LQR_Q = (1.0e5, 1.0, 1.0)
CONTROLLERS = ("lqr-fast", "lqr-encoder", "lqr", "pid")
FAST_CONTROLLERS = ("lqr-fast", "lqr-encoder")  # the ones fast_lqr_q designs
LATENCIES_MS = (0.0, 2.0, 5.0, 10.0)
SCALE = 0.3  # +-30 % on inertias and centre-of-mass height
PUSH_AT_S, PUSH_LEAN_DEG = 3.0, 3.0  # the push margin: a push this long after a release from this lean
PUSH_KEEP = 0.95  # --tune keeps only weights whose push margin is at least this much of the start's
CYCLE_DEG = 0.5  # a lean that keeps leaving this band in the last seconds is a limit cycle
LATE_S = 5.0  # ... the last seconds


def _scaled(params, factor):
    b = params.bike
    return {"bike__i1_kg_m2": b.i1_kg_m2 * factor, "bike__i2_kg_m2": b.i2_kg_m2 * factor,
            "bike__i3_kg_m2": b.i3_kg_m2 * factor}


def _friction(params, factor):
    m = params.motor
    return {"sim__plant": "4state", "motor__viscous_friction_n_m_s": m.viscous_friction_n_m_s * factor,
            "motor__static_friction_n_m": m.static_friction_n_m * factor}


def mismatches(params):
    """(label, changes) of the grid, each a dict of section__key changes to the simulated bike."""
    return [
        ("nominal", {}),
        ("k_t from stall torque", {"motor__torque_constant_from": "stall_torque"}),
        ("inertias -30 %", _scaled(params, 1.0 - SCALE)),
        ("inertias +30 %", _scaled(params, 1.0 + SCALE)),
        ("COM height -30 %", {"bike__l1_m": params.bike.l1_m * (1.0 - SCALE)}),
        ("COM height +30 %", {"bike__l1_m": params.bike.l1_m * (1.0 + SCALE)}),
        ("no friction", _friction(params, 0.0)),
        ("friction x3", _friction(params, 3.0)),
        ("battery empty (5 %)", {"battery__state_of_charge": 0.05}),
        ("battery full", {"battery__state_of_charge": 1.0}),
        ("latency +5 ms", {"timing__actuation_delay_us": params.timing.actuation_delay_us + 5000.0}),
        ("latency +10 ms", {"timing__actuation_delay_us": params.timing.actuation_delay_us + 10000.0}),
    ]


def random_mismatches(params, n, seed):
    """n random combinations of every mismatch within the grid's ranges (the test set)."""
    rng = random.Random(seed)
    out = []
    for k in range(n):
        changes = {}
        if rng.random() < 0.5:
            changes["motor__torque_constant_from"] = "stall_torque"
        changes.update(_scaled(params, rng.uniform(1.0 - SCALE, 1.0 + SCALE)))
        changes["bike__l1_m"] = params.bike.l1_m * rng.uniform(1.0 - SCALE, 1.0 + SCALE)
        changes.update(_friction(params, rng.uniform(0.0, 3.0)))
        changes["battery__state_of_charge"] = rng.uniform(0.05, 1.0)
        changes["timing__actuation_delay_us"] = params.timing.actuation_delay_us + rng.uniform(0.0, 10000.0)
        out.append(("random %d" % (k + 1), changes))
    return out


def corner(params):
    """Every mismatch together, each factor in the direction that lowers the physical limit (a worse
    bike whatever the gains), with the most latency."""
    grid = dict(mismatches(params))
    changes = {}
    for pair in (("k_t from stall torque", "nominal"), ("inertias -30 %", "inertias +30 %"),
                 ("COM height -30 %", "COM height +30 %"), ("no friction", "friction x3"),
                 ("battery empty (5 %)", "battery full")):
        changes.update(grid[min(pair, key=lambda label: dynamic_limit_deg(params.replace(**grid[label])))])
    changes.update(grid["latency +10 ms"])
    return changes


def behaviour(belief, controller, gains, truth, hold_s, seed=0):
    """From 1 deg at rest, noisy sensors: ("settles", max |lean| of the last 5 s), ("cycles", the same:
    it keeps leaving +-0.5 deg) or ("falls", None)."""
    r = simulate(arm_anywhere(belief),
                 Scenario(controller=controller, lean_deg=1.0, duration_s=hold_s, seed=seed,
                          push_torque_n_m=0.0), gains=gains, plant_params=truth)
    if r.metrics["stop_reason"].startswith("fell"):
        return "falls", None
    t, lean = r.recorder.column("t_s"), r.recorder.column("true_lean_deg")
    late = max(abs(l) for ti, l in zip(t, lean) if ti >= t[-1] - LATE_S)
    return ("settles" if late <= CYCLE_DEG else "cycles"), late


def push_margin_n_m(belief, controller, gains, truth, tolerance_n_m=0.005, seed=0):
    """The largest push [N m, 0.05 s] PUSH_AT_S after a release from PUSH_LEAN_DEG that the bike survives
    (3 s more): a disturbance while the wheel still turns from the recovery."""
    lo, hi = 0.0, 0.4
    while hi - lo > tolerance_n_m:
        mid = 0.5 * (lo + hi)
        s = Scenario(controller=controller, lean_deg=PUSH_LEAN_DEG, duration_s=PUSH_AT_S + 3.0, seed=seed,
                     push_at_s=PUSH_AT_S, push_torque_n_m=mid)
        if simulate(belief, s, gains=gains, plant_params=truth).metrics["stop_reason"].startswith("fell"):
            hi = mid
        else:
            lo = mid
    return lo


def envelope_calls(belief, controller, gains, truths, hold_s, tolerance_deg):
    """The sbmb.sim.parallel calls of the envelope on each simulated bike of truths [(label, params)]."""
    return [(max_recoverable_lean_deg, (belief, controller, hold_s, False, tolerance_deg),
             {"gains": gains, "plant_params": truth}) for _, truth in truths]


def grid_truths(params, corner_changes, extra=()):
    """[(label, simulated bike)] of the grid, the corner and extra [(label, changes)]."""
    return [(label, params.replace(**changes))
            for label, changes in mismatches(params) + [("corner", corner_changes)] + list(extra)]


def worst_case(belief, gains, controller, params, hold_s, tolerance_deg, corner_changes, extra=(), jobs=None):
    """(results on the grid + corner + extra, the worst (label, envelope))."""
    truths = grid_truths(params, corner_changes, extra)
    envelopes = run_calls(envelope_calls(belief, controller, gains, truths, hold_s, tolerance_deg), jobs)
    results = [(label, e) for (label, _), e in zip(truths, envelopes)]
    return results, min(results, key=lambda r: r[1])


def with_weights(params, q, driver_model=True):
    """The belief with these fast_lqr_q weights (driver_model False: sim.hardware.without_driver_model)."""
    belief = params.replace(controller__fast_lqr_q=list(q))
    return belief if driver_model else without_driver_model(belief)


def tune(params, hold_s, tolerance_deg, rounds=2, log=print, driver_model=True, jobs=None):
    """Coordinate search over fast_lqr_q (factors of 10 on each weight) maximising lqr-fast's worst
    envelope on the grid and the corner, among weights whose push margin on the nominal bike keeps
    PUSH_KEEP of the start's; ties go to the better nominal envelope. Returns the best weights."""
    best_q = tuple(params.controller.fast_lqr_q)
    scores = {}
    corner_changes = corner(params)

    def score(q):
        if q not in scores:
            belief = with_weights(params, q, driver_model)
            gains = design_gains(belief)
            results, worst = worst_case(belief, gains, "lqr-fast", params, hold_s, tolerance_deg,
                                        corner_changes, jobs=jobs)
            scores[q] = (worst[1], dict(results)["nominal"], worst[0],
                         push_margin_n_m(belief, "lqr-fast", gains, params))
            log("  %s: worst %.3f deg (%s), nominal %.3f deg, push margin %.3f N m"
                % ((_q(q),) + scores[q][:1] + scores[q][2:3]
                   + scores[q][1:2] + scores[q][3:]))
        return scores[q]

    start = score(best_q)
    floor = PUSH_KEEP * start[3]
    best = start
    for _ in range(rounds):
        improved = False
        for i in range(3):
            for factor in (10.0, 0.1):
                q = tuple(w * factor if j == i else w for j, w in enumerate(best_q))
                if q in scores:
                    continue
                s = score(q)
                if s[3] >= floor and s[:2] > best[:2]:
                    best_q, best, improved = q, s, True
        if not improved:
            break
    log("best %s (push margin kept above %.3f N m)" % (_q(best_q), floor))
    return best_q


def _q(q):
    return "[%s]" % ", ".join("%.3g" % w for w in q)


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML, what the controllers believe (default: "
                        "the shipped bike)")
    parser.add_argument("--hold", type=float, default=20.0, metavar="S",
                        help="hold time after recovery [s] (default 20)")
    parser.add_argument("--tolerance", type=float, default=0.05, metavar="DEG",
                        help="bisection tolerance [deg] (default 0.05)")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS,
                        metavar="NAME", help="controllers to measure (default: %s)" % " ".join(CONTROLLERS))
    parser.add_argument("--test", type=int, default=6, metavar="N",
                        help="random mismatch combinations the gains were not chosen on (default 6; 0: none)")
    parser.add_argument("--seed", type=int, default=1, metavar="N",
                        help="seed of the random combinations (default 1)")
    parser.add_argument("--no-latency", action="store_true", help="skip the latency table")
    parser.add_argument("--tune", action="store_true",
                        help="search fast_lqr_q for the best worst case on the grid first, and print it")
    parser.add_argument("--no-driver-model", action="store_true",
                        help="the controllers believe an ideal driver and a frictionless motor (the design "
                        "model without the L293D and friction); the simulated bikes stay the same")
    parser.add_argument("--json", action="store_true", help="the figures as JSON on stdout (the tables go to "
                        "stderr)")
    add_jobs(parser)


def run(args):
    return tables_or_json(args, _run, args)


def _run(args):
    """Prints the tables; returns their figures."""
    if not getattr(args, "verbose", 0):  # hundreds of runs: their arming and falls only with -v
        logging.getLogger("sbmb.supervisor").setLevel(logging.ERROR)
    params = load_params(args.config)
    usage = Usage(args.jobs)
    modelled = not args.no_driver_model
    if args.tune:
        q = tune(params, args.hold, args.tolerance, driver_model=modelled, jobs=args.jobs)
        params = with_weights(params, q)
        print("chosen fast_lqr_q = %s (put it in [controller] of the bike file)\n" % _q(q))
    chosen_q = tuple(params.controller.fast_lqr_q)
    sets = [("nominal", with_weights(params, NOMINAL_FAST_LQR_Q, modelled)),
            ("chosen", with_weights(params, chosen_q, modelled))]
    if chosen_q == NOMINAL_FAST_LQR_Q:
        sets = sets[1:]
    print("sbmb bench robust: recovery envelope [deg] from rest, noisy sensors, hold %.0f s, tolerance %.2f "
          "deg; the controllers believe %s%s" % (args.hold, args.tolerance, params.source,
                                                 "" if modelled else " without its driver model (ideal "
                                                 "driver, no friction)"))
    print("fast_lqr_q: nominal %s (tuned on the idealized bike), chosen %s (the configuration's)"
          % (_q(NOMINAL_FAST_LQR_Q), _q(chosen_q)))
    test = random_mismatches(params, args.test, args.seed)
    corner_changes = corner(params)
    corner_bike = params.replace(**corner_changes)
    limits = {label: dynamic_limit_deg(params.replace(**c))
              for label, c in mismatches(params) + [("corner", corner_changes)] + test}
    truths = grid_truths(params, corner_changes, test)
    cases, calls = [], []  # every controller's runs in one sweep, so that every core stays busy
    for controller in args.controllers:
        for name, belief in sets if controller in FAST_CONTROLLERS else sets[-1:]:
            gains = design_gains(belief)
            cases.append((controller, name))
            calls += envelope_calls(belief, controller, gains, truths, args.hold, args.tolerance)
            calls.append((max_recoverable_lean_deg, (belief, controller, args.hold, False, args.tolerance),
                          {"gains": gains, "criterion": "survive", "plant_params": corner_bike}))
            calls.append((behaviour, (belief, controller, gains, corner_bike, args.hold), {}))
    done = iter(run_calls(calls, args.jobs))
    columns_of = {}
    for controller, name in cases:
        results = [(label, next(done)) for label, _ in truths]
        columns_of.setdefault(controller, []).append((name, results, next(done), next(done)))
    summary = list(columns_of.items())
    for controller, columns in summary:
        _print_controller(controller, columns, limits)
    figures = {"config": params.source, "hold_s": args.hold, "tolerance_deg": args.tolerance,
               "driver_model": modelled, "test": args.test, "seed": args.seed,
               "weights": {name: {"q": list(belief.controller.fast_lqr_q),
                                  "text": _q(belief.controller.fast_lqr_q)} for name, belief in sets},
               "limits_deg": limits, "corner": corner_changes,
               "controllers": _print_summary(summary, len(test), limits)}
    if not args.no_latency:
        figures["latency"] = _latency_table(params, args.controllers, args.hold, args.tolerance, modelled,
                                            args.jobs)
    usage.report("sbmb bench robust")
    return figures


def _print_controller(controller, columns, limits):
    print("\n%s" % controller)
    head = "%-26s %8s" % ("simulated bike", "limit")
    for name, *_ in columns:
        head += " %10s %7s" % (name, "/limit")
    print(head)
    labels = [label for label, _ in columns[0][1]]
    for i, label in enumerate(labels):
        limit = limits[label]
        line = "%-26s %8.3f" % (label, limit)
        for _, results, _, _ in columns:
            e = results[i][1]
            line += " %10.3f %7.3f" % (e, e / limit)
        print(line)
    for name, _, stays_up, small in columns:
        print("  %s gains on the corner bike: stays up from up to %.3f deg; from 1 deg it %s"
              % (name, stays_up, small[0] if small[1] is None else "%s (max |lean| %.2f deg in the last 5 s)"
                 % small))


def _case(label, envelope, limits):
    return {"bike": label, "envelope_deg": envelope, "limit_deg": limits[label],
            "of_limit": envelope / limits[label]}


def _print_summary(summary, n_test, limits):
    """Prints the worst cases; returns {controller: {gains name: figures}}."""
    print("\nworst case per controller [deg]: envelope on the worst single mismatch, on the %d random "
          "combinations (never tuned on), and on the corner (envelope / stays up)" % n_test)
    print("%-12s %-8s %22s %12s %16s %15s" % ("controller", "gains", "worst single", "worst test", "corner",
                                              "nominal bike"))
    figures = {}
    for controller, columns in summary:
        base = dict(columns[0][1])["nominal"]
        for name, results, stays_up, small in columns:
            single = min((e, label) for label, e in results if label not in ("corner",)
                         and not label.startswith("random"))
            test = [e for label, e in results if label.startswith("random")]
            nominal = dict(results)["nominal"]
            print("%-12s %-8s %8.3f %-13s %12s %7.3f / %6.3f %8.3f (%+.3f)"
                  % (controller, name, single[0], "(%s)" % single[1][:11], _fmt(min(test) if test else None),
                     dict(results)["corner"], stays_up, nominal, nominal - base))
            tests = [(e, label) for label, e in results if label.startswith("random")]
            worst_test = min(tests) if tests else None
            figures.setdefault(controller, {})[name] = {
                "bikes": [_case(label, e, limits) for label, e in results],
                "worst_single": _case(single[1], single[0], limits),
                "worst_test": None if worst_test is None else _case(worst_test[1], worst_test[0], limits),
                "corner": _case("corner", dict(results)["corner"], limits), "corner_stays_up_deg": stays_up,
                "from_1deg_on_corner": {"behaviour": small[0], "late_max_deg": small[1],
                                        "text": small[0] if small[1] is None
                                        else "%s (last 5 s within ±%.2f°)" % small},
                "nominal_deg": nominal}
    return figures


def _fmt(v):
    return "-" if v is None else "%.3f" % v


def _latency_table(params, controllers, hold_s, tolerance_deg, driver_model=True, jobs=None):
    """Envelope against a pure sample-to-actuation delay on the idealized timing, for the shipped actuator
    and an ideal one, each believed by the controller (driver_model False: neither is)."""
    print("\nenvelope [deg] against the sample-to-actuation latency (timing idealized, then a pure delay; "
          "the L293D adds its own PWM period wait, 0.5 ms on average at 1 kHz)")
    print("%-12s %-8s %s" % ("controller", "driver", " ".join("%8.0f ms" % t for t in LATENCIES_MS)))
    rows, calls = [], []
    for actuator, base in (("l293d", params), ("ideal", ideal_actuator(params))):
        belief = base if driver_model else without_driver_model(base)
        gains = design_gains(belief)
        for controller in controllers:
            rows.append((controller, actuator, dynamic_limit_deg(base)))
            calls += envelope_calls(belief, controller, gains,
                                    [(t, ideal_timing(base, t / 1e3)) for t in LATENCIES_MS],
                                    hold_s, tolerance_deg)
    done = iter(run_calls(calls, jobs))
    figures = {"latencies_ms": list(LATENCIES_MS), "rows": []}
    for controller, actuator, limit in rows:
        row = [next(done) for _ in LATENCIES_MS]
        print("%-12s %-8s %s   (limit %.3f)"
              % (controller, actuator, " ".join("%11.3f" % e for e in row), limit))
        figures["rows"].append({"controller": controller, "driver": actuator, "limit_deg": limit,
                                "envelope_deg": row})
    return figures

"""The bad-input corpus: every kind of bad file and value a user can hand the CLI.

`CASES`: (id, argv with {dir} for the case's folder, files {name: bytes or str}, what the one-line
error must name, rule). The rule: "refuse" (exit 2, one line naming what `names` lists), "handle"
(exit 0, or exit 2 with one line naming `names`: a damage the file may survive), "read" (exit 0:
what can still be read of a truncated log is read). `run_case` runs the real entry point
(sbmb.cli.main) in-process and returns (exit code, stderr, the exception that escaped or None). Used
by test_bad_inputs.py; also runnable on its own (`python tests/bad_inputs.py [--show WORD ...]`) to
count tracebacks and wrong accepts on any checkout (PYTHONPATH=CHECKOUT/src).
"""

import contextlib
import io
import json
import os
import sys
import tempfile

import bad_logs

GOOD_BIKE = open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src", "sbmb",
                              "data", "bike.toml")).read()


def bike(section, key, value):
    """The default bike with section.key set to the TOML text value (the key added when absent)."""
    lines, out, inside, done = GOOD_BIKE.splitlines(), [], None, False
    for line in lines:
        if line.startswith("["):
            if inside == section and not done:
                out.append("%s = %s" % (key, value))
                done = True
            inside = line.strip()[1:-1]
        if inside == section and line.split("=")[0].strip() == key:
            out.append("%s = %s" % (key, value))
            done = True
            continue
        out.append(line)
    if not done:
        out.append("[%s]\n%s = %s" % (section, key, value) if inside != section else "%s = %s" % (key, value))
    return "\n".join(out) + "\n"


SIM = ["sim", "--duration", "0.2", "--push", "0", "--no-plot", "--out", "{dir}/out"]
RUN = ["run", "--board", "sim", "--duration", "0.2", "--log", "{dir}/run.csv"]

CASES = []


def case(name, argv, files=None, names=(), rule=None):
    """names: what the one-line error must contain; () for input the command handles by its documented
    rules (exit 0 allowed, never a traceback). rule: see the module's docstring (default: "refuse"
    when names are given, else "handle")."""
    CASES.append((name, argv, files or {}, names, rule or ("refuse" if names else "handle")))


# --- the bike configuration (sbmb sim --config) -------------------------------------------------
case("bike missing", SIM + ["--config", "{dir}/nope.toml"], {}, ("nope.toml",))
case("bike not utf-8", SIM + ["--config", "{dir}/b.toml"], {"b.toml": b"[bike]\nl1_m = 0.03 # \xff\xfe\n"},
     ("b.toml",))
case("bike not toml", SIM + ["--config", "{dir}/b.toml"], {"b.toml": "[bike\nl1_m = "}, ("b.toml",))
case("bike empty", SIM + ["--config", "{dir}/b.toml"], {"b.toml": ""}, ("b.toml", "bike."))
case("bike deep array", SIM + ["--config", "{dir}/b.toml"], {"b.toml": "x = " + "[" * 100000 + "]" * 100000},
     ("b.toml",))
case("bike unknown section", SIM + ["--config", "{dir}/b.toml"], {"b.toml": GOOD_BIKE + "[bogus]\na = 1\n"},
     ("bogus",))
case("bike section not a table", SIM + ["--config", "{dir}/b.toml"], {"b.toml": "bogus = 3\n" + GOOD_BIKE},
     ("bogus",))
for sec, key, value, label in (
        ("bike", "l1_m", '"long"', "string for a number"), ("bike", "m1_kg", "true", "bool for a number"),
        ("bike", "m1_kg", "nan", "nan"), ("bike", "m2_kg", "inf", "inf"),
        ("bike", "m1_kg", "-0.5", "negative mass"),
        ("bike", "m1_kg", "1e300", "mass 1e300"), ("bike", "i2_kg_m2", "1e300", "inertia 1e300"),
        ("bike", "l1_m", "1e300", "length 1e300"), ("bike", "g_m_s2", "0", "zero gravity"),
        ("bike", "g_m_s2", "1e9", "gravity 1e9"), ("motor", "resistance_ohm", "0", "zero resistance"),
        ("motor", "nominal_voltage_v", "1e300", "voltage 1e300"),
        ("motor", "free_run_speed_rpm", "1e300", "rpm 1e300"),
        ("motor", "stall_current_a", "1e-300", "stall current 1e-300"),
        ("motor", "torque_constant_from", '"magic"', "bad choice"),
        ("motor", "inductance_h", "1e300", "inductance 1e300"),
        ("actuator", "supply_voltage_v", "1e6", "supply 1 MV"),
        ("actuator", "pwm_max", "0", "pwm_max 0"), ("actuator", "pwm_max", "1e9", "pwm_max float"),
        ("actuator", "pwm_max", "1000000000", "pwm_max 1e9"),
        ("imu", "accel_full_scale_g", "3", "accel range 3"),
        ("imu", "height_m", "1e300", "imu height 1e300"), ("loop", "rate_hz", "1e9", "rate_hz 1e9"),
        ("loop", "rate_hz", "0.001", "rate_hz 0.001"),
        ("loop", "physics_rate_hz", "1e12", "physics rate 1e12"),
        ("loop", "calibration_s", "1e9", "calibration 1e9 s"),
        ("loop", "calibration_s", "-1", "negative calibration"),
        ("loop", "spin_tail_us", "-5", "negative spin tail"),
        ("loop", "spin_tail_us", "2.5", "fractional spin tail"),
        ("supervisor", "arm_max_lean_deg", "30.0", "arm lean above fall lean"),
        ("supervisor", "fall_lean_deg", "1000", "fall lean 1000 deg"),
        ("supervisor", "stall_s", "0", "stall 0"),
        ("supervisor", "imu_stuck_samples", "2.5", "stuck samples float"),
        ("controller", "lqr_r", "0", "lqr_r 0"),
        ("controller", "lqr_q", "[1, 2]", "lqr_q of 2"), ("controller", "lqr_q", "[nan, 1, 1]", "lqr_q nan"),
        ("controller", "fast_lqr_q", "[-1, 1, 1]", "negative weight"),
        ("controller", "fast_lqr_q", "[1e300, 1, 1]", "weight 1e300"),
        ("sensor_model", "mag_soft_iron", "[[1, 0], [0, 1]]", "soft iron 2x2"),
        ("sensor_model", "mag_soft_iron", "[[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]]", "soft iron 1e308"),
        ("sensor_model", "gyro_bias_dps", '["a", 1, 2]', "bias of strings"),
        ("sensor_model", "accel_scale", "[0, 1, 1]", "zero scale"),
        ("sensor_model", "gyro_noise_dps_per_rt_hz", "1e300", "noise 1e300"),
        ("sim", "plant", '"5state"', "unknown plant"),
        ("bike", "l1_m", "{a = 1}", "table for a number"), ("bike", "unknown_m", "1", "unknown key")):
    case("bike " + label, SIM + ["--config", "{dir}/b.toml"], {"b.toml": bike(sec, key, value)},
         ("b.toml", key))

# --- board files (sbmb run --board) -------------------------------------------------------------
SIM_BOARD = 'name = "sim"\nfactory = "sbmb.sim.board:open_sim_board"\n'
PI_BOARD = 'name = "pi"\nfactory = "sbmb.hal.pi_board:open_pi_board"\n[gpio]\npin_factory = "mock"\n'
BRUN = ["run", "--duration", "0.2", "--log", "{dir}/run.csv", "--board", "{dir}/board.toml"]
for label, text, names in (
        ("missing", None, ("board.toml",)), ("not utf-8", b'name = "sim\xff"\n', ("board.toml",)),
        ("not toml", "name = ", ("board.toml",)), ("no factory", 'name = "sim"\n', ("board.toml", "factory")),
        ("factory os.system", 'name = "x"\nfactory = "os:system"\n', ("board.toml", "factory")),
        ("factory subprocess", 'name = "x"\nfactory = "subprocess:call"\n', ("board.toml", "factory")),
        ("factory not a board", 'name = "x"\nfactory = "sbmb.params:load_params"\n',
         ("board.toml", "factory")),
        ("factory missing function", 'name = "x"\nfactory = "sbmb.sim.board:nothing"\n',
         ("board.toml", "factory")),
        ("factory number", 'name = "x"\nfactory = 3\n', ("board.toml", "factory")),
        ("sim lean string", SIM_BOARD + '[sim]\nlean_deg = "x"\n', ("board.toml", "lean_deg")),
        ("sim seed float", SIM_BOARD + "[sim]\nseed = 1.5\n", ("board.toml", "seed")),
        ("sim hold nan", SIM_BOARD + "[sim]\nhold_s = nan\n", ("board.toml", "hold_s")),
        ("sim lean 1e300", SIM_BOARD + "[sim]\nlean_deg = 1e300\n", ("board.toml", "lean_deg")),
        ("sim unknown key", SIM_BOARD + "[sim]\nbogus = 1\n", ("board.toml", "bogus")),
        ("sim section not a table", SIM_BOARD + "sim = 3\n", ("board.toml", "sim")),
        ("pi pin string", PI_BOARD + '[wheel_motor]\nenable_pin = "twelve"\n', ("board.toml", "enable_pin")),
        ("pi pin negative", PI_BOARD + "[wheel_motor]\nenable_pin = -4\n", ("board.toml", "enable_pin")),
        ("pi pwm_hz nan", PI_BOARD + "[wheel_motor]\npwm_hz = nan\n", ("board.toml", "pwm_hz")),
        ("pi reverse string", PI_BOARD + '[wheel_motor]\nreverse = "yes"\n', ("board.toml", "reverse")),
        ("pi servo max 190", PI_BOARD + "[steer_servo]\nmax_deg = 190.0\n", ("board.toml", "max_deg")),
        ("pi baud string", PI_BOARD + '[bluetooth]\nbaud = "fast"\n', ("board.toml", "baud")),
        ("pi i2c bus float", PI_BOARD + "[i2c]\nbus = 1.5\n", ("board.toml", "bus")),
        ("pi imu range 3", PI_BOARD + "[imu]\naccel_range_g = 3\n", ("board.toml", "accel_range_g")),
        ("pi imu retries float", PI_BOARD + "[imu]\nretries = 2.5\n", ("board.toml", "retries")),
        ("pi imu stale negative", PI_BOARD + "[imu]\nstale_limit = -1\n", ("board.toml", "stale_limit")),
        ("pi imu rate string", PI_BOARD + '[imu]\nsample_rate_hz = "fast"\n',
         ("board.toml", "sample_rate_hz")),
        ("bridge heartbeat string", 'name = "bridge"\nfactory = "sbmb.hal.bridge.board:open_bridge_board"\n'
         '[link]\nheartbeat_s = "often"\n', ("board.toml", "heartbeat_s")),
        ("bridge alignment", 'name = "bridge"\nfactory = "sbmb.hal.bridge.board:open_bridge_board"\n'
         '[imu]\nalignment = ["x", "x", "z"]\n', ("board.toml", "alignment"))):
    case("board " + label, BRUN, {} if text is None else {"board.toml": text}, names)

# --- gains files (sbmb run --gains) ------------------------------------------------------------
GRUN = RUN + ["--gains", "{dir}/g.json"]
SHIPPED = json.load(open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src",
                                      "sbmb", "data", "gains", "bike.json")))


def gains(**changes):
    g = json.loads(json.dumps(SHIPPED))
    for key, value in changes.items():
        if value is None:
            del g[key]
        else:
            g[key] = value
    return json.dumps(g)


def capture(**changes):
    c = dict(SHIPPED["capture"], **changes)
    return c


for label, text in (
        ("not utf-8", b'{"version": 2\xff}'), ("not json", "{"), ("empty", ""),
        ("deep json", "[" * 100000 + "]" * 100000), ("a list", "[1, 2, 3]"), ("version 1", '{"version": 1}'),
        ("no model", '{"version": 2}'), ("nan gains", gains(lqr_fast_discrete=[float("nan"), -37.0, -0.9])),
        ("infinite gains", gains(lqr_fast_discrete=[float("inf"), -37.0, -0.9])),
        ("gains of 2", gains(lqr_discrete=[1, 2])),
        ("gains strings", gains(lqr=["a", "b", "c"])), ("capture missing", gains(capture=None)),
        ("capture nan",
         gains(capture=capture(lean_rate_rad_s=[float("nan")] + SHIPPED["capture"]["lean_rate_rad_s"][1:]))),
        ("capture lean 9 rad",
         gains(capture=capture(lean_max_rad=[[9.0] * len(r) for r in SHIPPED["capture"]["lean_max_rad"]]))),
        ("capture unsorted",
         gains(capture=capture(wheel_speed_rad_s=SHIPPED["capture"]["wheel_speed_rad_s"][::-1]))),
        ("capture rate 1e300",
         gains(capture=capture(lean_rate_rad_s=[-1e300] + SHIPPED["capture"]["lean_rate_rad_s"][1:]))),
        ("capture lean true",
         gains(capture=capture(lean_max_rad=[[True] * len(r) for r in SHIPPED["capture"]["lean_max_rad"]]))),
        ("another bike", gains(model=dict(SHIPPED["model"], **{"bike.m1_kg": 9.0}))),
        ("gains 1e300", gains(lqr_fast_discrete=[1e300, -37.0, -0.9]))):
    case("gains " + label, GRUN, {"g.json": text}, ("g.json",))
case("gains k_lean beyond the tunable's range", GRUN,
     {"g.json": gains(lqr_fast_discrete=[-1e11, -37.0, -0.9])}, ("g.json", "lqr_fast_discrete"))
case("gains missing", GRUN, {}, ("g.json",))

# --- tunables overlays (sbmb run --tunables) ---------------------------------------------------
TRUN = RUN + ["--controller", "lqr-fast", "--tunables", "{dir}/t.toml"]  # the overlays are lqr-fast's
for label, value in (("nan", "nan"), ("inf", "-inf"), ("1e308", "1e308"), ("string", '"big"'),
                     ("bool", "true"), ("out of range", "1e7")):
    case("run tunables " + label, TRUN,
         {"t.toml": 'controller_name = "lqr-fast"\n[controller]\nk_lean = %s\n' % value},
         ("t.toml", "controller.k_lean"))

# --- calibration files (sbmb run --calibration) -------------------------------------------------
CAL = '{"format": "sbmb-calibration", "version": 1, "sensor": "sim:MPU-9250", %s}'
CRUN = RUN + ["--calibration", "{dir}/c.json"]
for label, body, names in (
        ("accel 1e308 identity",
         '"accel": {"B_m_s2": [0, 0, 0], "M": [[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]]}', ("M",)),
        ("accel 1e-200 identity",
         '"accel": {"B_m_s2": [0, 0, 0], "M": [[1e-200, 0, 0], [0, 1e-200, 0], [0, 0, 1e-200]]}', ("M",)),
        ("accel singular", '"accel": {"B_m_s2": [0, 0, 0], "M": [[1, 0, 0], [0, 1, 0], [0, 0, 0]]}', ("M",)),
        ("accel nan", '"accel": {"B_m_s2": [NaN, 0, 0], "M": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}',
         ("B_m_s2",)),
        ("accel bias 1e300", '"accel": {"B_m_s2": [1e300, 0, 0], "M": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}',
         ("B_m_s2",)),
        ("gyro bias 1e10", '"gyro": {"bias_rad_s": [1e10, 0, 0]}', ("bias_rad_s",)),
        ("gyro bias strings", '"gyro": {"bias_rad_s": ["a", 0, 0]}', ("bias_rad_s",)),
        ("mag 2x2", '"mag": {"b_ut": [0, 0, 0], "A": [[1, 0], [0, 1]]}', ("A",)),
        ("mag 1e308", '"mag": {"b_ut": [0, 0, 0], "A": [[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]]}',
         ("A",)),
        ("nothing", '"x": 1', ("c.json",))):
    case("calibration " + label, CRUN, {"c.json": CAL % body}, ("c.json",) + names)
case("calibration not utf-8", CRUN, {"c.json": b'{"format": "\xff"}'}, ("c.json",))
case("calibration deep json", CRUN, {"c.json": "[" * 100000 + "]" * 100000}, ("c.json",))
case("calibration not json", CRUN, {"c.json": "{"}, ("c.json",))

# --- IMU CSV for sbmb fuse -----------------------------------------------------------------------
HEAD = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n"
FUSE = ["fuse", "{dir}/imu.csv", "--out", "{dir}/att.csv"]
for label, text in (
        ("empty", ""), ("header only", HEAD), ("not numbers", HEAD + "a,b,c,d,e,f,g,h,i,j\n"),
        ("short row", HEAD + "0,0,0\n"),
        ("nan time", HEAD + "nan,0,0,0,0,0,-9.8,,,\n0.01,0,0,0,0,0,-9.8,,,\n"),
        ("time backwards", HEAD + "1,0,0,0,0,0,-9.8,,,\n0,0,0,0,0,0,-9.8,,,\n"),
        ("huge values", HEAD + "0,1e308,1e308,1e308,1e308,1e308,1e308,1e308,1e308,1e308\n"
         "0.01,1e308,1e308,1e308,1e308,1e308,1e308,1e308,1e308,1e308\n"),
        ("inf values", HEAD + "0,inf,0,0,0,0,-9.8,,,\n0.01,-inf,0,0,0,0,-9.8,,,\n"),
        ("no columns", "a,b\n1,2\n"), ("not utf-8", b"t,gyr_x\xff\n")):
    case("fuse " + label, FUSE, {"imu.csv": text}, ("imu.csv",))
case("fuse missing", FUSE, {}, ("imu.csv",))
case("fuse zero accelerometer", FUSE,  # the estimators' bad-sample rules: gyro only (docs/estimators.md)
     {"imu.csv": HEAD + "".join("%.2f,0,0,0,0,0,0,20,0,40\n" % (k * 0.01) for k in range(20))}, ())
case("fuse setting nan", FUSE + ["--filter", "kalman2", "--set", "q_angle=nan"],
     {"imu.csv": HEAD + "0,0,0,0,0,0,-9.8,,,\n0.01,0,0,0,0,0,-9.8,,,\n"}, ("q_angle",))
case("fuse setting unknown", FUSE + ["--filter", "kalman2", "--set", "bogus=1"],
     {"imu.csv": HEAD + "0,0,0,0,0,0,-9.8,,,\n"}, ("bogus",))
case("fuse setting text", FUSE + ["--filter", "kalman2", "--set", "q_angle=fast"],
     {"imu.csv": HEAD + "0,0,0,0,0,0,-9.8,,,\n0.01,0,0,0,0,0,-9.8,,,\n"}, ("q_angle",))
case("fuse setting bool", FUSE + ["--filter", "kalman2", "--set", "q_angle=true"],
     {"imu.csv": HEAD + "0,0,0,0,0,0,-9.8,,,\n0.01,0,0,0,0,0,-9.8,,,\n"}, ("q_angle",))
case("fuse setting 1e300", FUSE + ["--filter", "ahrs9", "--set", "acc_noise=1e300"],
     {"imu.csv": HEAD + "0,0,0,0,0,0,-9.8,,,\n0.01,0,0,0,0,0,-9.8,,,\n"}, ("acc_noise",))

# --- more gains files: numbers that cannot balance, the riding table, any JSON ---------------------
RIDING = SHIPPED["riding"]


def riding(**changes):
    r = json.loads(json.dumps(RIDING))
    r.update(changes)
    return r


def riding_row(k, damage):
    table = json.loads(json.dumps(RIDING["lqr_discrete"]))
    damage(table[k])
    return riding(lqr_discrete=table)


K_FAST = SHIPPED["lqr_fast_discrete"]
for label, text, names in (
        ("k_lean sign-flipped", gains(lqr_fast_discrete=[-K_FAST[0]] + K_FAST[1:]),
         ("lqr_fast_discrete", "z = ")),
        ("lqr_fast_discrete negated", gains(lqr_fast_discrete=[-k for k in K_FAST]),
         ("lqr_fast_discrete", "z = ")),
        ("lqr_discrete too weak", gains(lqr_discrete=[-20.0, -1.0, -0.1]), ("lqr_discrete", "z = ")),
        ("capture 1.5707 everywhere",
         gains(capture=capture(lean_max_rad=[[1.5707] * len(r) for r in SHIPPED["capture"]["lean_max_rad"]])),
         ("capture.lean_max_rad",)),
        ("riding wheel gains sign-flipped", gains(riding=riding(wheel_lqr_discrete=[840.0, -41.4, -0.83])),
         ("riding.wheel_lqr_discrete",)),
        ("riding row negated", gains(riding=riding_row(6, lambda K: K.__setitem__(0, [-k for k in K[0]]))),
         ("riding.lqr_discrete at 1.5 m/s",)),
        ("riding speeds reversed", gains(riding=riding(speeds_m_s=RIDING["speeds_m_s"][::-1])),
         ("speeds_m_s",)),
        ("riding speeds strings", gains(riding=riding(speeds_m_s=[str(v) for v in RIDING["speeds_m_s"]])),
         ("speeds_m_s",)),
        ("riding speed nan", gains(riding=riding(speeds_m_s=[float("nan")] + RIDING["speeds_m_s"][1:])),
         ("speeds_m_s",)),
        ("riding speed inf", gains(riding=riding(speeds_m_s=RIDING["speeds_m_s"][:-1] + [float("inf")])),
         ("speeds_m_s",)),
        ("riding row short", gains(riding=riding_row(3, lambda K: K[0].pop())), ("lqr_discrete[3]",)),
        ("riding row nan", gains(riding=riding_row(3, lambda K: K[1].__setitem__(2, float("nan")))),
         ("lqr_discrete[3]",)),
        ("riding row string", gains(riding=riding_row(3, lambda K: K[1].__setitem__(2, "0.1"))),
         ("lqr_discrete[3]",)),
        ("riding table short", gains(riding=riding(lqr_discrete=RIDING["lqr_discrete"][:-1])),
         ("lqr_discrete",)),
        ("riding not an object", gains(riding=[1, 2]), ("riding",)),
        ("riding no wheel gains",
         gains(riding={k: v for k, v in RIDING.items() if k != "wheel_lqr_discrete"}),
         ("wheel_lqr_discrete",)),
        ("integer of 5000 digits", '{"version": 2, "lqr": [' + "9" * 5000 + "]}", ()),
        ("model a list", gains(model=[1, 2]), ()),
        ("version huge", gains(version=10 ** 30), ()),
        ("NaN literal", gains().replace('"version": 2', '"version": NaN'), ()),
        ("utf-16", gains().encode("utf-16"), ()),
        ("lone surrogate", '{"version": 2, "model": {"\\ud800": 1}}', ())):
    case("gains " + label, GRUN, {"g.json": text}, ("g.json",) + names)
case("gains riding-wheel sign-flipped, run with it", GRUN + ["--controller", "riding-wheel"],
     {"g.json": gains(riding=riding(wheel_lqr_discrete=[840.0, -41.4, -0.83]))},
     ("g.json", "wheel_lqr_discrete"))

# --- more overlays: any TOML -------------------------------------------------------------------------
OVERLAY = 'controller_name = "lqr-fast"\n'
for label, text, names in (
        ("k_lean sign-flipped", OVERLAY + "[controller]\nk_lean = %r\n" % -K_FAST[0],
         ("controller.k_lean", "z = ")),
        ("gains negated", OVERLAY + "[controller]\nk_lean = %r\nk_rate = %r\nk_wheel = %r\n"
         % tuple(-k for k in K_FAST), ("controller.k_lean", "z = ")),
        ("k_rate zero", OVERLAY + "[controller]\nk_rate = 0.0\n", ("controller.k_rate", "z = ")),
        ("integer of 5000 digits", OVERLAY + "[controller]\nk_lean = " + "9" * 5000 + "\n", ()),
        ("integer 1e30", OVERLAY + "[controller]\nk_lean = " + "1" + "0" * 30 + "\n", ("controller.k_lean",)),
        ("negative integer of 5000 digits", OVERLAY + "[balance]\ntarget_deg = -" + "9" * 5000 + "\n", ()),
        ("a date", OVERLAY + "[controller]\nk_lean = 1979-05-27\n", ("controller.k_lean",)),
        ("a table for a number", OVERLAY + "[controller]\nk_lean = {a = 1}\n", ("controller.k_lean",)),
        ("a list for a number", OVERLAY + "[controller]\nk_lean = [1, 2]\n", ("controller.k_lean",)),
        ("an array of tables", OVERLAY + "[[controller]]\nk_lean = -840.0\n", ("controller",)),
        ("controller a number", OVERLAY + "controller = 3\n", ("controller",)),
        ("controller_name a number", "controller_name = 5\n", ("controller_name",)),
        ("controller_name another", 'controller_name = "pid"\n', ("controller_name",)),
        ("no controller_name", "[balance]\ntarget_deg = 1.0\n", ("controller_name",)),
        ("deep dotted key", OVERLAY + "a.b.c.d.e = 1\n", ()),
        ("deep array", OVERLAY + "x = " + "[" * 5000 + "]" * 5000 + "\n", ()),
        ("not utf-8", b'controller_name = "lqr-fast"\n# \xff\xfe\n', ()),
        ("not toml", OVERLAY + "[controller\n", ()),
        ("unknown group", OVERLAY + "[wheel]\nk = 1\n", ("wheel",)),
        ("nul byte", OVERLAY.encode() + b"\x00\n", ())):
    case("run tunables " + label, TRUN, {"t.toml": text}, ("t.toml",) + names)
case("bike integer of 5000 digits", SIM + ["--config", "{dir}/b.toml"],
     {"b.toml": bike("bike", "m1_kg", "9" * 5000)}, ("b.toml",))
case("bike negative integer of 5000 digits", SIM + ["--config", "{dir}/b.toml"],
     {"b.toml": bike("loop", "spin_tail_us", "-" + "9" * 5000)}, ("b.toml",))

# --- logs (sbmb replay, sbmb plot): CSV and MCAP, damaged or cut anywhere ---------------------------
LOGS = bad_logs.logs()
REPLAY_CSV = ["replay", "{dir}/run.csv", "--out", "{dir}/out", "--no-plot"]
REPLAY_MCAP = ["replay", "{dir}/run.mcap", "--out", "{dir}/out", "--no-plot"]
PLOT_CSV = ["plot", "{dir}/run.csv", "--out", "{dir}/run.png"]
META = LOGS["meta"]


def csv_files(data, meta=META):
    return {"run.csv": data, "run.meta.json": meta} if meta is not None else {"run.csv": data}


for fraction in (0.0, 0.002, 0.01):  # nothing, or inside the header: nothing to read
    case("log csv cut at %.1f %%" % (100 * fraction), REPLAY_CSV,
         csv_files(bad_logs.cut(LOGS["csv"], fraction)), ("run.csv",))
case("log csv cut in its first rows", REPLAY_CSV, csv_files(bad_logs.cut(LOGS["csv"], 0.03)), ("run.csv",),
     "handle")
for fraction in (0.2, 0.35, 0.5, 0.65, 0.8, 0.95, 0.999):  # a kill while writing: the rows before it are read
    case("log csv cut at %.1f %%" % (100 * fraction), REPLAY_CSV,
         csv_files(bad_logs.cut(LOGS["csv"], fraction)), rule="read")
for seed in range(12):
    case("log csv damaged %d" % seed, REPLAY_CSV, csv_files(bad_logs.flipped(LOGS["csv"], seed)),
         ("run.csv",), "handle")
for column in ("t_s", "t_us", "gyr_raw_x_rad_s", "acc_raw_z_m_s2", "state"):
    case("log csv without %s" % column, REPLAY_CSV, csv_files(bad_logs.without_column(LOGS["csv"], column)),
         ("run.csv", column))
for column in ("lean_deg", "pwm", "voltage_v", "wheel_speed_est_rad_s", "target_deg", "state"):
    case("plot csv without %s" % column, PLOT_CSV, csv_files(bad_logs.without_column(LOGS["csv"], column)),
         ("run.csv", column), "handle")
for column, text in (("t_s", ""), ("t_us", ""), ("t_s", "abc"), ("t_us", "1.5"), ("t_us", "x"),
                     ("t_s", "nan"),
                     ("t_s", "inf"), ("t_us", "nan"), ("t_us", "9" * 5000), ("gyr_raw_x_rad_s", "abc"),
                     ("lean_deg", "--")):
    case("log csv %s cell %r" % (column, text[:12]), REPLAY_CSV,
         csv_files(bad_logs.with_cell(LOGS["csv"], column, text)), ("run.csv", column))
case("log csv sensor value infinite", REPLAY_CSV,
     csv_files(bad_logs.with_cell(LOGS["csv"], "acc_raw_x_m_s2", "1e999")),
     ("run.csv",), "handle")  # kept as the loop saw it: the replayed supervisor's imu_nonfinite, as recorded
case("log csv t_us empty everywhere", REPLAY_CSV,
     csv_files(bad_logs.with_cell(LOGS["csv"], "t_us", "", None)), ("run.csv", "t_us"))
case("plot csv t_s empty", PLOT_CSV, csv_files(bad_logs.with_cell(LOGS["csv"], "t_s", "")),
     ("run.csv", "t_s"))
case("plot csv lean_deg text everywhere", PLOT_CSV,
     csv_files(bad_logs.with_cell(LOGS["csv"], "lean_deg", "x", None)), ("run.csv", "lean_deg"))
case("log csv time backwards", REPLAY_CSV, csv_files(bad_logs.with_cell(LOGS["csv"], "t_us", "5")),
     ("run.csv",), "handle")
case("log csv row of extra cells", REPLAY_CSV, csv_files(LOGS["csv"].replace(b"\n", b",1,2\n", 3)),
     ("run.csv",))
case("log csv not utf-8", REPLAY_CSV, csv_files(b"t_s,t_us\n\xff\xfe,1\n"), ("run.csv",))
case("log csv nul byte", REPLAY_CSV, csv_files(LOGS["csv"][:2000] + b"\x00" + LOGS["csv"][2000:]),
     ("run.csv",), "handle")
for label, meta in (
        ("deep", b"[" * 100000 + b"]" * 100000), ("deep object", b'{"a": ' * 5000 + b"1" + b"}" * 5000),
        ("not json", b"{"), ("not utf-8", b'{"config": "\xff"}'), ("a list", b"[1, 2]"), ("empty", b""),
        ("integer of 5000 digits", b'{"config": ' + b"9" * 5000 + b"}"),
        ("config a string", bad_logs.meta_with(META, config="bike")),
        ("config of another shape", bad_logs.meta_with(META, config={"bike": {"m1_kg": "heavy"}})),
        ("config deep", bad_logs.meta_with(META, config={"bike": json.loads("[" * 500 + "]" * 500)})),
        ("gains a number", bad_logs.meta_with(META, gains=5)),
        ("gains without lqr_fast_discrete", bad_logs.meta_with(META, gains={"version": 2, "model": {}})),
        ("gains of strings",
         bad_logs.meta_with(META, gains=dict(json.loads(META)["gains"], lqr_fast_discrete=["a"] * 3))),
        ("controller a number", bad_logs.meta_with(META, controller=7)),
        ("controller unknown", bad_logs.meta_with(META, controller="warp")),
        ("filter a list", bad_logs.meta_with(META, filter=[1])),
        ("filter_settings a list", bad_logs.meta_with(META, filter_settings=[1])),
        ("filter_settings bogus", bad_logs.meta_with(META, filter_settings={"bogus": 1})),
        ("controller_settings text", bad_logs.meta_with(META, controller_settings={"k_lean": "x"})),
        ("controller_settings a list", bad_logs.meta_with(META, controller_settings=[1])),
        ("calibration a number", bad_logs.meta_with(META, calibration=3))):
    case("log meta " + label, REPLAY_CSV, csv_files(LOGS["csv"], meta), ("run.meta.json",), "handle")
for fraction in (0.0005, 0.003, 0.02):  # the magic, the header, the metadata: no chunk complete
    case("log mcap cut at %.2f %%" % (100 * fraction), REPLAY_MCAP,
         {"run.mcap": bad_logs.cut(LOGS["mcap"], fraction)}, ("run.mcap",), "handle")
for fraction in (0.3, 0.5, 0.7, 0.9, 0.99, 0.9999):
    case("log mcap cut at %.2f %%" % (100 * fraction), REPLAY_MCAP,
         {"run.mcap": bad_logs.cut(LOGS["mcap"], fraction)}, rule="read")
for seed in range(16):
    case("log mcap damaged %d" % seed, REPLAY_MCAP, {"run.mcap": bad_logs.flipped(LOGS["mcap"], 100 + seed)},
         ("run.mcap",), "handle")
TELEMETRY = ("/sbmb/telemetry", "sbmb.Telemetry", bad_logs.TELEMETRY_SCHEMA)
for label, records, meta in (
        ("message not json", [TELEMETRY + (b"{",)], None),
        ("message a list", [TELEMETRY + (b"[1]",)], None),
        ("message deep", [TELEMETRY + (b"[" * 100000 + b"]" * 100000,)], None),
        ("message not utf-8", [TELEMETRY + (b'{"t_s": "\xff"}',)], None),
        ("message without t_us", [TELEMETRY + (b'{"t_s": 0.0}',)] * 3, None),
        ("message t_s text", [TELEMETRY + (b'{"t_s": "x", "t_us": 1}',)] * 3, None),
        ("message t_us float", [TELEMETRY + (b'{"t_s": 0.0, "t_us": 0.5}',)] * 3, None),
        ("schema not json", [("/sbmb/telemetry", "sbmb.Telemetry", b"{", b'{"t_s": 0.0}')], None),
        ("schema deep",
         [("/sbmb/telemetry", "sbmb.Telemetry", b"[" * 100000 + b"]" * 100000, b'{"t_s": 0.0}')], None),
        ("schema a list", [("/sbmb/telemetry", "sbmb.Telemetry", b"[1]", b'{"t_s": 0.0}')], None),
        ("metadata deep", [TELEMETRY + (b'{"t_s": 0.0, "t_us": 0}',)], "[" * 100000 + "]" * 100000),
        ("metadata not json", [TELEMETRY + (b'{"t_s": 0.0, "t_us": 0}',)], "{"),
        ("metadata a list", [TELEMETRY + (b'{"t_s": 0.0, "t_us": 0}',)], "[1]"),
        ("another program's", [("/camera", "image", b"{}", b"{}")], None)):
    case("log mcap " + label, REPLAY_MCAP, {"run.mcap": bad_logs.mcap_with(records, meta)}, ("run.mcap",),
         "handle")
case("plot mcap cut at 60 %", ["plot", "{dir}/run.mcap", "--out", "{dir}/run.png"],
     {"run.mcap": bad_logs.cut(LOGS["mcap"], 0.6)}, rule="read")
case("replay --set k_lean sign-flipped", REPLAY_CSV + ["--set", "controller.k_lean=%r" % -K_FAST[0]],
     csv_files(LOGS["csv"]), ("controller.k_lean", "z = "))
case("replay --set k_rate 0", REPLAY_CSV + ["--set", "controller.k_rate=0"], csv_files(LOGS["csv"]),
     ("controller.k_rate", "z = "))
case("replay --gains negated", REPLAY_CSV + ["--gains", "{dir}/g.json"],
     dict(csv_files(LOGS["csv"]), **{"g.json": gains(lqr_fast_discrete=[-k for k in K_FAST])}),
     ("g.json", "lqr_fast_discrete"))

# --- output paths --------------------------------------------------------------------------------
case("sim out under a file", SIM[:-1] + ["{dir}/f/out"], {"f": "a file"}, ("out",))
case("sim out in /proc", SIM[:-1] + ["/proc/sbmb/out"], {}, ("/proc/sbmb",))
case("run log under a file", ["run", "--board", "sim", "--duration", "0.2", "--log", "{dir}/f/run.csv"],
     {"f": "x"}, ("/f",))
case("design out in /proc", ["design", "--out", "/proc/sbmb/g.json"], {}, ("/proc/sbmb",))
case("design rate 0 Hz", ["design", "--rate-hz", "0", "--out", "{dir}/g.json"], {},
     ("--rate-hz 0", "rate_hz"))
case("fuse out under a file", ["fuse", "{dir}/imu.csv", "--out", "{dir}/f/a.csv"],
     {"f": "x", "imu.csv": HEAD + "0,0,0,0,0,0,-9.8,,,\n0.01,0,0,0,0,0,-9.8,,,\n"}, ("/f",))

# --- option values -------------------------------------------------------------------------------
for label, argv in (("lean nan", ["--lean", "nan"]), ("lean 1e9", ["--lean", "1e9"]),
                    ("lean -200", ["--lean", "-200"]),
                    ("push inf", ["--push", "inf"]), ("push-at nan", ["--push-at", "nan"])):
    case("sim " + label, SIM + argv, {}, (argv[0],))


def error_lines(err):
    """The error lines of stderr: everything but argparse's usage block."""
    lines, usage = [], False
    for line in err.strip().splitlines():
        if line.startswith("usage: "):
            usage = True
        elif usage and line.startswith(" "):
            continue
        else:
            usage = False
            lines.append(line)
    return lines


def clear(err, names):
    """One error line, naming everything in names."""
    lines = error_lines(err)
    return len(lines) == 1 and "error" in lines[0] and all(n in lines[0] for n in names)


def run_case(argv, files, folder):
    """(exit code, stderr text, escaped exception or None) of sbmb.cli.main on the case."""
    from sbmb import cli

    for name, content in files.items():
        path = os.path.join(folder, name)
        if content is None:
            continue
        with open(path, "wb") as f:
            f.write(content if isinstance(content, bytes) else content.encode())
    argv = [a.replace("{dir}", folder) for a in argv]
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = cli.main(argv)
            escaped = None
        except SystemExit as exc:  # argparse's usage errors
            code, escaped = exc.code, None
        except BaseException as exc:  # a traceback for the user
            code, escaped = None, exc
    return code, err.getvalue(), escaped


def verdict(code, err, escaped, names, rule):
    """"ok", "traceback", "accepted" (a bad input taken: the command ran, exit 0, or 3 for a run that
    ended with a fault, where it must be refused), "refused" (a log that can still be read, refused), or
    "unclear" (not one line naming what it must)."""
    if escaped is not None:
        return "traceback"
    if rule == "read":
        return "ok" if code == 0 else "refused"
    if code in (0, 3) and rule == "refuse":
        return "accepted"
    if code == 0:
        return "ok"
    if code != 2 or (names and not clear(err, names)) or (not names and len(error_lines(err)) != 1):
        return "unclear"
    return "ok"


if __name__ == "__main__":
    # --show WORD: also print the error line of every case whose id holds WORD (e.g. "cannot", "negated")
    shown = sys.argv[sys.argv.index("--show") + 1:] if "--show" in sys.argv else []
    counts = {}
    for name, argv, files, names, rule in CASES:
        with tempfile.TemporaryDirectory() as folder:
            code, err, escaped = run_case(argv, files, folder)
        v = verdict(code, err, escaped, names, rule)
        counts[v] = counts.get(v, 0) + 1
        if any(word in name for word in shown):
            print("%-44s exit %s: %s" % (name, code, err.strip().replace(folder, "DIR")))
        if v != "ok":
            detail = ("%s: %s"
                      % (type(escaped).__name__, str(escaped)[:100]) if escaped else err.strip()[-160:])
            print("%-9s %-44s %r" % (v.upper(), name, detail))
    print("%d cases: %d tracebacks, %d wrongly accepted, %d readable logs refused, %d not one line naming "
          "what they must"
          % (len(CASES), counts.get("traceback", 0), counts.get("accepted", 0), counts.get("refused", 0),
             counts.get("unclear", 0)))
    sys.exit(0)

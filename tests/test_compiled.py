"""The optional compiled build (tools/build_fast.py, sbmb.compiled): it computes what the .py files
compute, bit for bit, and a module whose .py changed since the build is imported from its .py."""

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import types

import pytest

from sbmb import cli, compiled

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(REPO, "src")
PXD = os.path.join(REPO, "tools", "fast_pxd")
# every module the build types (a .pxd in tools/fast_pxd), and sim.battery (small)
MODULES = sorted(set(["sbmb.sim.battery"] + [
    os.path.relpath(os.path.join(d, f), PXD)[:-4].replace(os.sep, ".")
    for d, _, files in os.walk(os.path.join(PXD, "sbmb")) for f in files if f.endswith(".pxd")]))

RUN = """
import hashlib, sys
from sbmb import compiled
if sys.argv[1] != "-":
    assert compiled.enable(sys.argv[1]) is not None
from sbmb.params import load_params
from sbmb.sim.scenario import Scenario, simulate
from sbmb.sim.rides import builtin, simulate_ride
params = load_params(None)
simulate(params, Scenario(duration_s=1.5, lean_deg=4.0), csv_path=sys.argv[2])
ride = builtin("figure8", params, 1.0)
ride.duration_s = 1.5
simulate_ride(params, ride, csv_path=sys.argv[2] + ".ride.csv")
print(",".join(compiled.loaded()))
"""


KERNEL = """
import math, random, sys
from sbmb import compiled
if sys.argv[1] != "-":
    assert compiled.enable(sys.argv[1]) is not None
from sbmb.sim import winding
assert (sys.argv[1] != "-") == ("sbmb.sim.winding" in compiled.loaded())
rnd = random.Random(7)
k = (1.2, 0.011, 1.9e-4, 0.012, 0.012, 5.1, 1.0 / 2.3e-3, 1.1e-5, 2.0e-3, 0.5)
cases = [(k, (rnd.uniform(-0.5, 0.5), rnd.uniform(-3, 3), rnd.uniform(-900, 900), rnd.uniform(-2, 2)),
          rnd.uniform(-8, 8), rnd.uniform(0, 2), rnd.uniform(-0.2, 0.2), rnd.choice((1e-3, 3.7e-4)),
          rnd.randint(1, 3)) for _ in range(300)]
nan, inf = float("nan"), float("inf")
cases += [(k, (0.1, 0.0, 0.0, 0.0), 0, 0, 0, 1e-3, 2),  # ints where floats go
          (tuple(int(v) if v > 1 else v for v in k), (0.1, 0.2, 3.0, 0.1), 6, 1, 0, 1e-3, 1),
          (k, (nan, 0.0, 0.0, 0.0), 1.0, 0.0, 0.0, 1e-3, 1),
          (k, (0.1, inf, 0.0, 0.0), 1.0, 0.0, 0.0, 1e-3, 1),
          (k, (inf, 0.0, 0.0, 0.0), 1.0, 0.0, 0.0, 1e-3, 1),
          (k, (0.1, 0.0, 1e308, 0.0), 1e308, 0.0, 0.0, 1e-3, 1),
          (k, (0.1, 0.0, 0.0, 0.0), 1.0, -5.1, 0.0, 1e-3, 1),  # no resistance left: division by zero
          (k, (0.1, 0.0, 0.0, 0.0), 1.0, 0.0, 0.0, -1e3, 1)]  # exp overflows
for case in cases:
    try:
        print(repr(winding.split_4state(*case)))
    except Exception as exc:
        print(type(exc).__name__)
"""

CSV_TEXT = """
import math, random, struct, sys
from sbmb import compiled
if sys.argv[1] != "-":
    assert compiled.enable(sys.argv[1]) is not None
from sbmb.logs.sinks import FastCsvLog
assert (sys.argv[1] != "-") == ("sbmb.logs.sinks" in compiled.loaded())
rnd = random.Random(3)
finite = []
while len(finite) < 40000:  # any finite double: every exponent, subnormals, both signs
    v = struct.unpack("<d", struct.pack("<Q", rnd.getrandbits(64)))[0]
    if math.isfinite(v):
        finite.append(v)
finite += [rnd.uniform(-1, 1) * 10.0 ** rnd.randint(-8, 18) for _ in range(40000)]
finite += [round(rnd.uniform(-1e6, 1e6), rnd.randint(0, 7)) for _ in range(20000)]  # few digits
for e in range(-330, 309):  # where repr and %.6g change layout, ties at 6 digits, powers of two
    for m in (1.0, 9.999999999999999, 9.9999995, 9.999995, 1.0000005, 2.5, 1.5):
        finite += [m * 10.0 ** e, math.nextafter(m * 10.0 ** e, 0.0), math.nextafter(m * 10.0 ** e, 2e308)]
finite += [2.0 ** e for e in range(-1074, 1024)] + [0.0, -0.0, 5e-324, 2.2250738585072014e-308,
                                                    1.7976931348623157e308]
finite += [float(k) for k in range(-20, 20)] + [1e16, 1e17, 123456789012345678.0, 0.0001, 1e-05, 0.1 + 0.2]
others = [None, True, False, 0, -7, 2 ** 63 - 1, -2 ** 63, 2 ** 63, -2 ** 64, 10 ** 30, "", "armed", "a,b",
          'say "x"', "two\\nlines", "caf\\u00e9", float("nan"), -float("nan"), float("inf"), -float("inf")]
names = ("t_s", "lean_deg", "lean_rate_deg_s", "gyr_raw_x_rad_s", "pwm", "voltage_v", "state")
rows = []
for k in range(0, len(finite), 6):
    row = dict(zip(names, finite[k:k + 6]))
    row["state"] = rnd.choice(others)
    rows.append(row)
for k in range(400):  # every kind of value in every column, and rows without some columns
    rows.append({n: rnd.choice(others + finite[:50]) for n in names if rnd.random() < 0.9})
class Row(dict):
    pass
rows.append(Row(t_s=1.5, state="a dict subclass"))
path = sys.argv[2]
for every in (50, 7):
    log = FastCsvLog(path, columns=names, flush_every=every)
    for row in rows:
        log.write(row)
    log.close()
    with open(path, encoding="utf-8") as f:
        text = f.read()
    print(len(text.splitlines()), len(text), text.count("e+"), text.count("e-"), text.count("nan"))
    sys.stdout.flush()
    sys.stdout.buffer.write(text.encode())
"""


RIDING_KERNELS = """
import random, sys
from sbmb import compiled
if sys.argv[1] != "-":
    assert compiled.enable(sys.argv[1]) is not None
from sbmb.params import load_params
from sbmb.sim import riding_plant as rp
assert (sys.argv[1] != "-") == ("sbmb.sim.riding_plant" in compiled.loaded())
rnd = random.Random(11)
nan, inf = float("nan"), float("inf")
plants = [rp.RidingPlant(load_params(None), 100.0)]
four = rp.RidingPlant(load_params(None), 100.0)
four.four_state = True
plants.append(four)
cases = []
for _ in range(150):
    plant = rnd.choice(plants)
    plant.set_steer_command_rad(rnd.uniform(-0.4, 0.4))
    plant.set_wheel_drive(rnd.uniform(-8, 8), rnd.uniform(0, 2))
    plant.set_drive_drive(rnd.uniform(-6, 6), rnd.uniform(0, 1))
    plant.push(rnd.choice((0.0, rnd.uniform(-0.1, 0.1))), 1.0)
    q, motor = plant._rates_now()
    s = (rnd.uniform(-0.4, 0.4), rnd.uniform(-0.05, 0.05), rnd.uniform(-900, 900), rnd.uniform(-0.4, 0.4),
         rnd.uniform(-2, 3), rnd.uniform(-7, 7))
    x = s[:5] + (rnd.uniform(0, 9), rnd.uniform(-9, 9), rnd.uniform(-9, 9), s[5], rnd.uniform(-3, 3))
    inputs = (plant.steer_cmd_rad, plant.source_v, plant.series_ohm, rnd.uniform(-0.1, 0.1),
              plant.drive_source_v, plant.drive_series_ohm)
    cases += [(rp.free_rates, (q,) + s), (rp.free_wheel_speed, (q, s[1], s[2], s[3])),
              (rp.rk4_free, (q, motor, plant.four_state, x, rnd.choice((1e-3, 2.5e-3)), rnd.randint(1, 3),
                             False)),
              (rp.rk4_free, (q, motor, plant.four_state, x, 1e-3, 1, True)),
              (rp.motion, (plant._motion_constants, rnd.random() < 0.2) + inputs + s + (0.09,))]
    x1, x0, f0, f1 = rp.rk4_free(q, motor, plant.four_state, x, 2.5e-3, 1, True)
    instants, motions = sorted(rnd.uniform(-1e-3, 3e-3) for _ in range(3)), []
    rp.hermite_motions(plant._motion_constants, inputs, rnd.choice((0.0, 1.0)), x0, f0, x1, f1, 0.0, 2.5e-3,
                       2.5e-3 - 1e-9, instants, 0.09, motions)
    cases.append((tuple, (motions + instants,)))  # the motions, and the instants left in the list
q, motor = plants[1]._rates_now()
k = plants[1]._motion_constants
x = (0.1, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
ints = (0, 0, 0, 0, 1, 0, 0, 0, 0, 0)
def swap(t, i, value):
    return t[:i] + (value,) + t[i + 1:]
for bad in (nan, inf, -inf, 1e308):
    for i in range(6):
        s = swap(x[:5] + (x[8],), i, bad)
        cases += [(rp.free_rates, (q,) + s),
                  (rp.motion, (k, False) + (0.1, 3.0, 1.0, 0.0, 2.0, 0.5) + s + (0.09,))]
    for i in (0, 1, 2, 3, 4, 8, 9):
        cases += [(rp.rk4_free, (q, motor, True, swap(x, i, bad), 1e-3, 1, True))]
cases += [(rp.free_rates, (q,) + ints[:5] + (0,)),  # ints where floats go
          (rp.rk4_free, (q, motor, False, ints, 1e-3, 2, False)),  # the current passes through, an int
          (rp.rk4_free, (q, motor, 1, ints, 1, 1, True)),
          (rp.motion, (k, 0, 0, 3, 1, 0, 2, 0) + ints[:5] + (0, 0)),
          (rp.free_rates, (swap(q, 1, 0.0),) + x[:5] + (0.0,)),  # servo time constant 0: division by zero
          (rp.free_wheel_speed, (swap(q, 4, 0.0), 0.0, 0.0, 0.0)),  # no frame inertia
          (rp.rk4_free, (q, swap(motor, 2, 0.0), True, x, 1e-3, 1, False)),  # no resistance
          (rp.rk4_free, (q, swap(motor, 4, 0.0), True, x, 1e-3, 1, False)),  # no inductance
          (rp.motion, (swap(k, 17, -plants[1].drive_series_ohm), False, 0.1, 3.0, 1.0, 0.0, 2.0, 0.0)
           + x[:5] + (0.0, 0.09)),  # the drive's resistance cancelled
          (rp.rk4_free, (q, motor, True, x, -1e3, 1, False))]  # exp overflows
x1, x0, f0, f1 = rp.rk4_free(q, motor, True, x, 1e-3, 1, True)
inputs = (0.1, 3.0, 1.0, 0.0, 2.0, 0.5)
cases += [(rp.hermite_motions, (k, inputs, 0.0, x0, f0, x1, f1, 0.0, 0.0, 1.0, [0.5], 0.09, [])),  # h = 0
          (rp.hermite_motions, (k, inputs, 0.0, x0, f0, x1, f1, 0.0, 1e-3, 1.0, [nan, 0.5], 0.09, []))]
def floats(r):  # the typed kernels' ints come back as floats (the same values); the rest as they are
    if isinstance(r, tuple):
        return tuple(floats(v) for v in r)
    return float(r) if type(r) is int else r
for f, args in cases:
    try:
        print(f.__name__, repr(floats(f(*args))))
    except Exception as exc:
        print(f.__name__, type(exc).__name__)
"""

CLASSES = """
import copy, importlib, math, pickle, random, sys
from sbmb import compiled
if sys.argv[1] != "-":
    assert compiled.enable(sys.argv[1]) is not None
from sbmb.params import load_params
from sbmb.sim.battery import Battery
from sbmb.sim.board import SimBoard, standing_plant
from sbmb.sim.plant import Plant
from sbmb.sim.actuators import IdealDriver, motor_drivers
for name in sys.argv[2:]:  # each class a .pxd declares is an extension type in the build (not a heap type)
    module, cls = name.rsplit(".", 1)
    heap = bool(getattr(importlib.import_module(module), cls).__flags__ & (1 << 9))
    assert heap == (sys.argv[1] == "-"), name
params = load_params(None)
def show(label, f):
    try:
        print(label, repr(f()))
    except Exception as exc:
        print(label, type(exc).__name__)
b = Battery(2, 2, 2, 0, 0, 1, 0)  # ints stay ints where the .py keeps them
show("ints", lambda: (b.cells_series, b.capacity_ah, b.state_of_charge, b.charge_drawn_ah, b.voltage_v(0)))
b.advance(1, 0)
show("advanced", lambda: (b.state_of_charge, b.charge_drawn_ah, b.report()))
show("no charge", lambda: Battery(2, 2, 0, 0.1, 0.05, 0.5, 0).advance(1.0, 1.0))  # ZeroDivisionError
b.load_w = None  # any object where the .py takes one
show("none", lambda: b.voltage_v(1.0))
show("nan", lambda: Battery(state_of_charge=float("nan")).voltage_v(float("inf")))
plant = standing_plant(params, 2.0)
plant.set_voltage(5)
plant.t_s, plant.held = 0, 1
show("plant", lambda: (plant.source_v, plant.series_ohm, plant.t_s, plant.held, plant.n_states))
plant.held = False
plant.push(1, 1)
plant.advance(0.01)
show("pushed", lambda: (plant.x, plant.t_s, plant.push_until_s))
plant.x = (float("nan"), 0.0, float("inf"), 0.0)
show("nan plant", lambda: (plant.advance(0.002), plant.x))
plant.x = (0.0, 0.0, 1e308, 0.0)
plant.set_voltage(1e308)
show("overflow", lambda: (plant.advance(0.002), plant.x))
show("no rate", lambda: Plant(plant.c, 4, 0))  # ZeroDivisionError
from sbmb.sim.winding import imu_motion_4state  # math's functions on objects (pymath.pxd)
nan, inf = float("nan"), float("inf")
for x in ((0, 0, 0, 0), (1e-300, 2.0, 3.0, 0.5), (inf, 0.0, 0.0, 0.0), (0.1, 0.0, nan, 0.0)):
    plant.x = x
    show("imu motion", lambda: imu_motion_4state(plant, 0.1))
plant.note = "mine"  # an attribute the class does not set
plant.advance = lambda duration_s: "patched"  # a method replaced on the instance
show("own", lambda: (plant.note, plant.advance(1.0), Plant.__name__, type(plant).__module__))
class Sub(Plant):
    extra = 3
    def advance(self, duration_s):
        self.t_s = "sub"
sub = Sub(plant.c, 3, 1000.0)
sub.advance(1.0)
show("sub", lambda: (sub.t_s, sub.extra, isinstance(sub, Plant)))
del plant.advance  # the class's again
again = pickle.loads(pickle.dumps(plant))
show("pickle", lambda: (type(again).__name__, again.x, again.t_s, again.note, copy.copy(plant).x))
plant = standing_plant(params, 2.0)  # a method a cpdef one calls, replaced: the replacement is called
plant.lean_acceleration = lambda: 5.0
show("replaced", lambda: plant.imu_motion(0.1))
del plant.lean_acceleration
show("restored", lambda: plant.imu_motion(0.1))
class Lean(Plant):
    def lean_acceleration(self):
        return -5.0
lean = Lean(plant.c, 4, 1000.0)
show("overridden", lambda: lean.imu_motion(0.1))
Lean.lean_acceleration = lambda self: 7.0  # the subclass changed afterwards
show("changed", lambda: lean.imu_motion(0.1))
board = SimBoard(params)
calls = []
board._drivers_due = lambda t_s: calls.append(t_s) or True
board.clock.sleep_until_us(20000)
show("board's own", lambda: (len(calls), board.plant.t_s))
board = SimBoard(params)
board.scripted_arm_s, board.simulated = 1.5, False  # an instance's own over the class's
show("board", lambda: (board.scripted_arm_s, board.simulated, SimBoard.simulated, board.plant.n_states))
driver = IdealDriver(255)
driver.command(100, 0.001)
show("driver", lambda: (driver.output(1, 8), driver.next_event_s, driver.advance(0.002), driver.output(1, 8)))
from sbmb.control.actuator_model import chopper_mean_current  # typed, math.exp and log C's
rnd = random.Random(5)
chopper = [(rnd.uniform(-0.2, 1.2), rnd.choice((5e-4, 1e-3)), rnd.uniform(-9, 9), rnd.uniform(0, 9),
            rnd.uniform(0.5, 6), rnd.uniform(0, 9), rnd.uniform(0.5, 6), rnd.choice((0.0, 1e-4, 2.3e-3)))
           for _ in range(200)]
chopper += [(0.5, 1e-3, 1.0, 8.0, 0.0, 8.0, 5.0, 2e-3), (0.5, 1e-3, 1.0, 8.0, 5.0, 8.0, 0.0, 2e-3),
            (0.5, 1e-3, nan, 8.0, 5.0, 8.0, 5.0, 2e-3), (0.5, 1e-3, 1.0, inf, 5.0, 8.0, 5.0, 2e-3),
            (0.5, 1e-3, -8.0, 8.0, 5.0, -8.0, 5.0, 2e-3), (1, 1, 0, 8, 5, 8, 5, 0), (0, 1, 0, 8, 5, 8, 5, 1),
            (0.5, 1e-3, 1.0, 8.0, 5.0, 8.0, 5.0, 1e-300), (0.5, 1e-3, 1.0, 8.0, 5.0, 8.0, 5.0, -1.0)]
for case in chopper:
    show("chopper", lambda: chopper_mean_current(*case))
from sbmb.core import finite  # cpdef, and math.isfinite C's (pymath.pxd)
class Number:
    def __float__(self):
        return 2.5
for v in (0, True, -0.0, 1e308, nan, inf, -inf, None, "x", 10 ** 400, Number(), [1.0]):
    show("finite", lambda: (finite.is_finite(v), finite.clamp(v, 6), finite.safe_pwm(v, 255)))
    show("all finite", lambda: finite.all_finite([1.0, v]))
wheel, drive = motor_drivers(params)
wheel.command(-200, 0.0)
show("l293d", lambda: (wheel.output(0.5, 7.4, 1.0), wheel.pwm, wheel.direction, wheel.report()))
from sbmb.sim.imu_model import ImuErrorModel, _normal_pairs  # C doubles; math's sqrt, log, cos, sin C's
rnd = random.Random(7)
show("normal pairs", lambda: _normal_pairs(rnd.random))
for u in ((0.0, 0.0), (0.25, 0.5), (1, 0), (0.5, 1.0), (nan, 0.5), (inf, 0.5), (0.5, -inf), (0.5, "x")):
    draws = iter(u * 6)  # 1 - 1.0 is log(0): ValueError; -inf: sqrt(-inf), ValueError
    show("normal pairs", lambda: _normal_pairs(lambda: next(draws)))
model = ImuErrorModel(params, 500.0, seed=3)
model._rng.gauss(0.0, 1.0)  # a pair half used: gauss itself continues it
show("gauss continued", lambda: (model._normals(), model._normals()))
show("imu sample", lambda: model.sample(0.5, (0.1, 0.2, 0.3), (0.0, 0.0, -9.81), (20.0, 0.0, 40.0)))
from sbmb.fusion.kalman2 import AngleBiasKalman, Kalman2  # extension types, slots of objects
k = AngleBiasKalman(1e-6, 1e-8, 1e-3, 1, 0)  # ints stay ints where the .py keeps them
show("kalman ints", lambda: (k.angle, k.bias, k.p00, k.p01, k.p11))
k.predict(1, 0)
k.correct(0.5, innovation=1)
show("kalman steps", lambda: (k.angle, k.bias, k.p00, k.p01, k.p11))
show("kalman zero", lambda: AngleBiasKalman(0.0, 0.0, 0.0, 0.0, 0.0).correct(1.0))  # ZeroDivisionError
f = Kalman2(q_angle=2e-6)
for i in range(50):
    f.update((0.01 * i, -0.02, 0.0), (0.1 * i, -0.5, -9.8), None, 0.002 if i != 20 else nan)
show("kalman2", lambda: (f.roll, f.pitch, f.gyro_bias, f.quaternion, f._started, f.yaw, f.settings))
f.roll_filter.predict = lambda rate, dt: None  # a method replaced on the instance a cpdef one calls
f.update((1.0, 1.0, 0.0), (0.0, 0.0, -9.8), None, 0.002)
f.note = 1
show("kalman2 own", lambda: (f.roll, f.pitch, f.note))
again = pickle.loads(pickle.dumps(Kalman2()))
show("kalman2 pickle", lambda: (type(again).__name__, again.roll, again.roll_filter.p00, copy.copy(f).pitch))
from sbmb.fusion import quaternion as quat  # C doubles; math's sqrt, sin, cos C's
from sbmb.hal import imu_frames
qs = [(1.0, 0.0, 0.0, 0.0), (0.5, -0.5, 0.5, 0.5), (0.1, 0.2, -0.3, 0.9), (0.0, 0.0, 0.0, 0.0),
      (nan, 0.0, 0.0, 1.0), (inf, 0.0, 0.0, 0.0), (1e200, 1e200, 0.0, 0.0), (-0.0, 1e-300, 0.0, 0.0)]
for q in qs:
    show("quaternion", lambda: (quat.normalize(q), quat.multiply(q, qs[2]), quat.rotate(q, (1.0, -2.0, 0.5)),
                                quat.to_matrix(q), quat.rotate_inverse(q, (0.0, 0.0, 9.8))))
for r in ((0.0, 0.0, 0.0), (1e-13, 0.0, -1e-13), (0.3, -0.2, 0.1), (nan, 0.0, 0.0), (inf, 0.0, 0.0),
          (3, 0, 4)):
    show("rotation vector", lambda: (quat.from_rotation_vector(*r), quat.integrate_gyro(qs[2], *r, 0.01)))
show("not a number", lambda: quat.multiply(qs[0], (1.0, "x", 0.0, 0.0)))  # TypeError
show("imu frames", lambda: (imu_frames.rotate(((1, 2, 3), (0, 1, 0), (0, 0, 1)), (1, 0, 2)),
                            imu_frames.ak8963_to_chip((1, -2, 3)), imu_frames.clipped((0, 32767, 1))))
"""


def _sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def _typed_classes():
    """module.Class of each `cdef class` in the .pxd files."""
    out = []
    for m in MODULES:
        path = os.path.join(PXD, *m.split(".")) + ".pxd"
        if os.path.isfile(path):
            out += ["%s.%s" % (m, line.split()[2].split("(")[0].rstrip(":"))
                    for line in open(path).read().splitlines() if line.startswith("cdef class ")]
    return out


def _can_compile():
    if importlib.util.find_spec("Cython") is None:
        return "Cython is not installed (pip install 'sbmb[compiled]')"
    if not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")):
        return "Python's headers are not installed"
    if shutil.which((sysconfig.get_config_var("CC") or "cc").split()[0]) is None:
        return "no C compiler"
    if shutil.which((sysconfig.get_config_var("CXX") or "c++").split()[0]) is None:
        return "no C++ compiler (the CSV log's text is C++)"
    return None


def _python(script, *args):
    env = dict(os.environ, PYTHONPATH=SRC)
    env.pop(compiled.ENV, None)
    return subprocess.run([sys.executable, "-c", script] + list(args), env=env, check=True,
                          capture_output=True, text=True, cwd=REPO).stdout


def _run(build, csv):
    out = _python(RUN, build, csv)
    return out.split()[-1] if out.strip() else ""


def test_a_compiled_sim_writes_the_csv_of_the_python_one(tmp_path):
    reason = _can_compile()
    if reason:
        pytest.skip(reason)
    build = str(tmp_path / "build")
    subprocess.run([sys.executable, os.path.join(REPO, "tools", "build_fast.py"), "--out", build, "--jobs",
                    "2", "--modules"] + MODULES, check=True, capture_output=True, cwd=REPO)
    stamp = json.load(open(os.path.join(build, compiled.STAMP)))
    assert sorted(stamp["modules"]) == MODULES
    assert stamp["modules"]["sbmb.sim.winding"]["needs"] == ["sbmb.sim.plant"]  # its typed argument
    pure, fast = str(tmp_path / "pure.csv"), str(tmp_path / "fast.csv")
    assert _run("-", pure) == ""
    assert _run(build, fast).split(",") == MODULES  # the run did use them
    for suffix in ("", ".ride.csv"):  # the standing bike's sim and a ride
        with open(pure + suffix, "rb") as a, open(fast + suffix, "rb") as b:
            pure_bytes, fast_bytes = a.read(), b.read()
        assert pure_bytes.count(b"\n") > 100
        assert fast_bytes == pure_bytes
    # the typed kernel (tools/fast_pxd/sbmb/sim/winding.pxd) answers as the Python one, edge cases included
    pure_kernel, fast_kernel = _python(KERNEL, "-"), _python(KERNEL, build)
    assert len(pure_kernel.splitlines()) == 308 and "nan" in pure_kernel and "Error" in pure_kernel
    assert fast_kernel == pure_kernel
    # so do the riding plant's (tools/fast_pxd/sbmb/sim/riding_plant.pxd)
    pure_kernel, fast_kernel = _python(RIDING_KERNELS, "-"), _python(RIDING_KERNELS, build)
    assert len(pure_kernel.splitlines()) == 988 and "nan" in pure_kernel and "Error" in pure_kernel
    assert fast_kernel == pure_kernel
    # so does the CSV log's C++ text (tools/fast_pxd/cxx_csv_text.pxd): any finite double, the layouts'
    # edges, ties at six digits, ints, text, None, NaN and inf, missing cells, a row that is no dict
    pure_text = _python(CSV_TEXT, "-", str(tmp_path / "pure_text.csv"))
    assert pure_text.splitlines()[0].split()[0] == "19664" and "caf\u00e9" in pure_text
    assert _python(CSV_TEXT, build, str(tmp_path / "fast_text.csv")) == pure_text
    # so does each class typed as an extension type: ints, None, NaN, errors, own attributes, instance
    # methods (also where a cpdef method calls them), subclasses, pickling
    typed = _typed_classes()
    assert len(typed) > 20
    pure_probe, fast_probe = _python(CLASSES, "-", *typed), _python(CLASSES, build, *typed)
    assert len(pure_probe.splitlines()) == 291 and "Error" in pure_probe and "patched" in pure_probe
    assert fast_probe == pure_probe
    # the build is current, and --check says when a source changed
    check = [sys.executable, os.path.join(REPO, "tools", "build_fast.py"), "--out", build, "--check",
             "--modules"] + MODULES
    assert subprocess.run(check, capture_output=True, cwd=REPO).returncode == 0
    stamp["modules"]["sbmb.sim.winding"]["key"] = "0" * 64
    with open(os.path.join(build, compiled.STAMP), "w") as f:
        json.dump(stamp, f)
    assert subprocess.run(check, capture_output=True, cwd=REPO).returncode == 1


def test_a_cxx_kernel_without_a_cxx_compiler_is_one_line(tmp_path):
    """build_fast compiles sbmb.logs.sinks as C++ (its .pxd cimports cxx_csv_text); with no C++ compiler
    on PATH it says so in one line and builds nothing."""
    if importlib.util.find_spec("Cython") is None:
        pytest.skip("Cython is not installed (pip install 'sbmb[compiled]')")
    out = subprocess.run([sys.executable, os.path.join(REPO, "tools", "build_fast.py"), "--out",
                          str(tmp_path / "build"), "--modules", "sbmb.logs.sinks", "sbmb.sim.battery"],
                         capture_output=True, text=True, cwd=REPO, env=dict(os.environ, PATH=str(tmp_path)))
    assert out.returncode == 2 and not os.path.exists(tmp_path / "build")
    assert out.stderr.startswith("build_fast: a C++17 compiler is needed for sbmb.logs.sinks (")
    assert len(out.stderr.splitlines()) == 1


def test_a_module_whose_source_changed_is_imported_from_its_py(tmp_path):
    so = tmp_path / ("battery" + compiled.ext_suffix())
    so.write_bytes(b"not a module")
    source = os.path.join(SRC, "sbmb", "sim", "battery.py")
    entry = {"file": so.name, "sha256": _sha(source)}
    finder = compiled.CompiledFinder(str(tmp_path), {"sbmb.sim.battery": entry})
    spec = finder.find_spec("sbmb.sim.battery", [os.path.join(SRC, "sbmb", "sim")])
    assert isinstance(spec.loader, importlib.machinery.ExtensionFileLoader)
    assert spec.origin == str(so)
    stale = compiled.CompiledFinder(str(tmp_path), {"sbmb.sim.battery": dict(entry, sha256="0" * 64)})
    assert stale.find_spec("sbmb.sim.battery", [os.path.join(SRC, "sbmb", "sim")]) is None
    assert stale.stale == ["sbmb.sim.battery"]
    missing = compiled.CompiledFinder(str(tmp_path), {"sbmb.sim.battery": dict(entry, file="gone.so")})
    assert missing.find_spec("sbmb.sim.battery", [os.path.join(SRC, "sbmb", "sim")]) is None
    assert finder.find_spec("sbmb.sim.board", [os.path.join(SRC, "sbmb", "sim")]) is None  # not in the build


def test_a_module_is_loaded_only_with_the_modules_whose_types_it_uses(tmp_path, monkeypatch):
    sim = [os.path.join(SRC, "sbmb", "sim")]
    for name in ("winding", "plant"):
        (tmp_path / (name + compiled.ext_suffix())).write_bytes(b"not a module")
    entries = {"sbmb.sim.winding": {"file": "winding" + compiled.ext_suffix(), "needs": ["sbmb.sim.plant"],
                                    "sha256": _sha(os.path.join(sim[0], "winding.py"))},
               "sbmb.sim.plant": {"file": "plant" + compiled.ext_suffix(),
                                  "sha256": _sha(os.path.join(sim[0], "plant.py"))}}
    monkeypatch.delitem(sys.modules, "sbmb.sim.plant", raising=False)  # not imported yet
    finder = compiled.CompiledFinder(str(tmp_path), entries)
    spec = finder.find_spec("sbmb.sim.winding", sim)
    assert spec.origin == str(tmp_path / entries["sbmb.sim.winding"]["file"])
    stale = dict(entries, **{"sbmb.sim.plant": dict(entries["sbmb.sim.plant"], sha256="0" * 64)})
    finder = compiled.CompiledFinder(str(tmp_path), stale)
    assert finder.find_spec("sbmb.sim.winding", sim) is None  # its Plant would be the .py's class
    assert finder.held == ["sbmb.sim.winding"] and finder.stale == ["sbmb.sim.plant"]
    as_python = types.ModuleType("sbmb.sim.plant")  # imported from its .py: not the build's types
    as_python.__spec__ = importlib.util.spec_from_file_location("sbmb.sim.plant",
                                                                os.path.join(sim[0], "plant.py"))
    monkeypatch.setitem(sys.modules, "sbmb.sim.plant", as_python)
    assert compiled.CompiledFinder(str(tmp_path), entries).find_spec("sbmb.sim.winding", sim) is None
    missing = subprocess.run([sys.executable, os.path.join(REPO, "tools", "build_fast.py"), "--out",
                              str(tmp_path / "b"), "--modules", "sbmb.sim.winding"], capture_output=True,
                             text=True, cwd=REPO)
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "sbmb.sim.plant" in missing.stderr


def test_a_stamp_of_another_interpreter_is_no_build(tmp_path):
    (tmp_path / compiled.STAMP).write_text(json.dumps({"ext_suffix": ".cpython-27.so", "modules": {}}))
    assert compiled.read_stamp(str(tmp_path)) is None
    (tmp_path / compiled.STAMP).write_text("{")
    assert compiled.read_stamp(str(tmp_path)) is None


def test_compiled_is_refused_for_the_bike(monkeypatch, capsys):
    monkeypatch.delenv(compiled.ENV, raising=False)
    assert cli.main(["--compiled", "run", "--board", "sim"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "offline commands" in err[0] and "not run" in err[0]


def test_compiled_without_a_build_is_refused(tmp_path, monkeypatch, capsys):
    if compiled.finder() is not None:
        pytest.skip("this test process runs on a compiled build (SBMB_COMPILED)")
    monkeypatch.setenv(compiled.ENV, str(tmp_path))  # a folder with no build in it
    assert cli.main(["--compiled", "sim", "--no-plot", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no compiled build" in err[0] and str(tmp_path) in err[0]
    assert compiled.finder() is None

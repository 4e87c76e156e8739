import math

from sbmb.identify.excitation import Chirp, Prbs, Ramps, Steps, prbs_bits
from sbmb.identify.experiments import balance_experiment


def test_prbs_is_a_maximum_length_sequence():
    bits = prbs_bits(2 * 511, seed=1)
    assert bits[:511] == bits[511:]  # period 511 ...
    assert all(bits[:k] != bits[k:k + k] for k in range(1, 256))  # ... and no shorter one
    assert sum(bits[:511]) == 256  # 2^(n-1) ones, 2^(n-1) - 1 zeros
    runs, n = [], 1
    for a, b in zip(bits[:511], bits[1:512]):
        if a == b:
            n += 1
        else:
            runs.append(n)
            n = 1
    assert max(runs) == 9  # the longest run of a 9-bit register


def test_prbs_holds_each_bit_and_chirp_sweeps():
    p = Prbs(0.02, 0.25, seed=5)
    assert {p.value(t) for t in (0.0, 0.1, 0.24)} == {p.value(0.0)} and abs(p.value(0.0)) == 0.02
    c = Chirp(1.0, 0.1, 2.0, 10.0)
    # zero crossings get closer together as the frequency rises from 0.1 to 2 Hz
    t = [i * 1e-3 for i in range(10001)]
    crossings = [a for a, b in zip(t, t[1:]) if c.value(a) <= 0.0 < c.value(b)
                 or c.value(a) > 0.0 >= c.value(b)]
    gaps = [b - a for a, b in zip(crossings, crossings[1:])]
    assert gaps[0] > 5 * gaps[-1]
    assert abs(1.0 / (2.0 * gaps[-1]) - 2.0) < 0.2
    s = Steps([(0.5, 2.0), (0.0, 3.0)])
    assert (s.value(1.9), s.value(2.0), s.value(4.9), s.value(6.0), s.duration_s) == (0.5, 0.0, 0.0, 0.0, 5.0)
    assert math.isclose(Chirp(2.0, 1.0, 1.0, 5.0).value(0.25), 2.0)


def test_the_sweep_is_a_trapezoid_under_the_prbs_and_ends_where_it_began():
    r = Ramps([(0.0, 0.0), (1.0, 2.0), (3.0, 2.0), (4.0, -1.0)])
    assert ([r.value(t) for t in (-1.0, 0.5, 2.0, 3.5, 9.0)] == [0.0, 1.0, 2.0, 0.5, -1.0]
            and r.amplitude == 2.0)
    experiment = balance_experiment(amplitude_deg=0.5, sweep_s=40.0)
    assert [p.name for p in experiment.phases] == ["settle", "prbs", "sweep", "chirp"]
    sweep = experiment.phases[2].signal
    lean = [math.degrees(sweep.value(t)) for t in (0.0, 5.0, 20.0, 35.0, 40.0)]
    assert [round(v, 9) for v in lean] == [0.0, 1.0, -1.0, 1.0, 0.0]  # up one side, the other, back
    # the wheel's speed follows the lean's integral: a quarter up, a half down, a quarter up: back to rest
    area = sum(sweep.value((k + 0.5) * 0.01) for k in range(4000)) * 0.01
    assert abs(area) < 1e-12
    assert math.isclose(math.degrees(experiment.amplitude()), 1.0)
    assert [p.name for p in balance_experiment().phases] == ["settle", "prbs", "chirp"]

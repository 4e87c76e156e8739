"""Can these gains balance the bike we believe we have? The closed loop's eigenvalues, at run time.

Gains arrive from a gains file, an overlay, `--set`, the live page and the RC link's line protocol; a
sign slip (k_lean 840 for -840) is in range and still drops the bike within 0.1 s. So before they are
used, the closed loop of the believed model with these gains is formed and its eigenvalues must lie
inside the unit circle:

- standing (`standing_model`): the 3-state model of thesis eq. 5.24 (sbmb.control.dlqr), ZOH at the
  loop rate, u = -K (lean, lean rate, wheel speed);
- riding (`riding_model(params).at(v)`): sbmb.control.riding_design's model, the same equations in
  scalar form, at each speed of the gain table, u = -K r with the runtime vector r mapped onto the
  model's state as the design's own report does (K_z = K_r pinv(T)).

`unstable_eigenvalue(Ad, Bd, K)` returns the eigenvalue of largest modulus when it is on or outside
the unit circle (else None), as (real, imaginary). Eigenvalues of the (at most 4 x 4) closed loop
come from its characteristic polynomial (Faddeev-LeVerrier, of (A_cl - I) / Ts, whose roots are well
apart where z crowds near 1) and Durand-Kerner's iteration, in real arithmetic on (re, im) pairs.
Runtime half, MicroPython-safe (no numpy, no complex type needed): the Pi without the offline
stack and the Pico run it at load and before any live change.
"""

from sbmb.control.dlqr import continuous_model, inverse, matmul, transpose, zoh
from sbmb.errors import ConfigError

ITERATIONS = 400
TOLERANCE = 1e-12


def standing_model(params):
    """(Ad, Bd) of the standing 3-state model at the loop rate."""
    from sbmb.control.plant_constants import PlantConstants

    A, B = continuous_model(PlantConstants(params))
    return zoh(A, B, 1.0 / params.loop.rate_hz)


def closed_loop(Ad, Bd, K):
    """A - B K for K a list of gain rows (one per input) or, for one input, a flat list."""
    rows = K if isinstance(K[0], (list, tuple)) else [K]
    n, m = len(Ad), len(rows)
    return [[Ad[i][j] - sum(Bd[i][k] * rows[k][j] for k in range(m)) for j in range(n)] for i in range(n)]


def eigenvalues(M, scale=1.0):
    """Eigenvalues of a small real matrix as (re, im) pairs; `scale` (the sample time): found as
    1 + scale * the eigenvalues of (M - I) / scale, which spreads the roots of a sampled loop."""
    n = len(M)
    N = [[(M[i][j] - (1.0 if i == j else 0.0)) / scale for j in range(n)] for i in range(n)]
    return [(1.0 + scale * re, scale * im) for re, im in roots(characteristic(N))]


def unstable_eigenvalue(Ad, Bd, K, ts_s):
    """The closed loop's eigenvalue of largest modulus if it is >= 1, else None."""
    worst = max(eigenvalues(closed_loop(Ad, Bd, K), ts_s), key=_modulus2)
    return worst if _modulus2(worst) >= 1.0 else None


def describe(z):
    re, im = z
    text = "%.4f" % re if abs(im) < 5e-5 else "%.4f%+.4fj" % (re, im)
    return "z = %s (|z| = %.4f)" % (text, _modulus2(z) ** 0.5)


def standing_refusal(Ad, Bd, K, ts_s, what):
    """"" when the standing gains K balance the model, else the line that says why not, naming `what`
    (the gain or the gains entry, with its value)."""
    z = unstable_eigenvalue(Ad, Bd, K, ts_s)
    if z is None:
        return ""
    return ("%s cannot balance the believed model: with K = [%s] its closed loop (3-state, ZOH at %.0f Hz) "
            "has the eigenvalue %s, outside the unit circle" % (what, _numbers(K), 1.0 / ts_s, describe(z)))


def check_gains_balance(gains, params, path):
    """ConfigError naming the file, the entry, its values and the unstable eigenvalue, unless every
    set of state-feedback gains in `gains` balances the believed model (standing and riding)."""
    ts = 1.0 / params.loop.rate_hz
    Ad, Bd = standing_model(params)
    entries = [(key, gains[key]) for key in ("lqr_discrete", "lqr_fast_discrete", "lqr") if key in gains]
    riding = gains.get("riding")
    if riding is not None:
        entries.append(("riding.wheel_lqr_discrete", riding["wheel_lqr_discrete"]))
    for key, K in entries:
        refusal = standing_refusal(Ad, Bd, K, ts, key)
        if refusal:
            raise ConfigError("%s: %s" % (path, refusal))
    if riding is not None:
        model = riding_model(params)
        for v, K in zip(riding["speeds_m_s"], riding["lqr_discrete"]):
            Ad5, Bd5 = model.at(v)
            z = unstable_eigenvalue(Ad5, Bd5, model.state_gains(K), ts)
            if z is not None:
                raise ConfigError("%s: riding.lqr_discrete at %g m/s cannot balance the believed riding "
                                  "model: with K = [[%s], [%s]] its closed loop (ZOH at %.0f Hz) has the "
                                  "eigenvalue %s, outside the unit circle"
                                  % (path, v, _numbers(K[0]), _numbers(K[1]), 1.0 / ts, describe(z)))


class RidingModel:
    """sbmb.control.riding_design.RidingModel in scalar form: z = (lean, lean momentum, wheel absolute
    speed, steer), u = (wheel voltage, servo command); `at(v)` the ZOH (Ad, Bd) at speed v,
    `state_gains(K)` runtime gains (2 x 5) as gains on z (2 x 4)."""

    def __init__(self, params):
        from sbmb.control.plant_constants import PlantConstants
        from sbmb.control.steer_servo import SteerServo
        from sbmb.control.whipple import canonical_matrices

        c = PlantConstants(params)
        self.g = params.bike.g_m_s2
        self.M, self.C1, self.K0, self.K2 = canonical_matrices(params.geometry, self.g)
        self.i2 = c.wheel_inertia_kg_m2
        self.torque_per_volt = c.k_t_n_m_a / c.resistance_ohm
        self.k_e = c.k_e_v_s
        self.servo_s = SteerServo(params).time_constant_s
        self.ts_s = 1.0 / params.loop.rate_hz
        mf, mls = self.M[0][0], self.M[0][1]
        T = [[1.0, 0, 0, 0, 0], [0, mf, 0, 0, mls], [0, 1.0, 1.0, 0, 0], [0, 0, 0, 1.0, 0]]
        Tt = transpose(T)
        self._pinv_t = matmul(Tt, inverse(matmul(T, Tt)))  # 5 x 4: T has full row rank

    def _rows(self):
        """lean, lean rate, wheel speed, steer, steer rate as rows over (z, u)."""
        mf, mls, ts = self.M[0][0], self.M[0][1], self.servo_s
        lean = [1.0, 0, 0, 0, 0, 0]
        steer = [0, 0, 0, 1.0, 0, 0]
        steer_rate = [((1.0 if k == 5 else 0.0) - steer[k]) / ts for k in range(6)]
        lean_rate = [((1.0 if k == 1 else 0.0) - mls * steer_rate[k]) / mf for k in range(6)]
        wheel = [(1.0 if k == 2 else 0.0) - lean_rate[k] for k in range(6)]
        return lean, lean_rate, wheel, steer, steer_rate

    def at(self, v_m_s):
        lean, lean_rate, wheel, steer, steer_rate = self._rows()
        torque = [self.torque_per_volt * ((1.0 if k == 4 else 0.0) - self.k_e * wheel[k]) for k in range(6)]
        g, C1, K0, K2 = self.g, self.C1, self.K0, self.K2
        p_rate = [-v_m_s * C1[0][1] * steer_rate[k] - g * K0[0][0] * lean[k]
                  - (g * K0[0][1] + v_m_s ** 2 * K2[0][1]) * steer[k] - torque[k] for k in range(6)]
        AB = [lean_rate, p_rate, [t / self.i2 for t in torque], steer_rate]
        return zoh([row[:4] for row in AB], [row[4:] for row in AB], self.ts_s)

    def state_gains(self, K):
        return matmul([list(row) for row in K], self._pinv_t)


def riding_model(params):
    return RidingModel(params)


def characteristic(M):
    """Coefficients [1, c1, ..., cn] of det(s I - M) (Faddeev-LeVerrier)."""
    n = len(M)
    coeffs = [1.0]
    Mk = [[0.0] * n for _ in range(n)]
    for k in range(1, n + 1):
        AM = matmul(M, Mk) if k > 1 else [[0.0] * n for _ in range(n)]
        Mk = [[AM[i][j] + (coeffs[-1] if i == j else 0.0) for j in range(n)] for i in range(n)]
        AMk = matmul(M, Mk)
        coeffs.append(-sum(AMk[i][i] for i in range(n)) / k)
    return coeffs


def roots(coeffs):
    """Roots of the monic polynomial [1, c1, ..., cn] as (re, im) pairs (Durand-Kerner)."""
    n = len(coeffs) - 1
    radius = 1.0 + max(abs(c) for c in coeffs[1:]) if n else 1.0
    z = [_cmul((radius, 0.0), _cpow((0.4, 0.9), k)) for k in range(n)]
    for _ in range(ITERATIONS):
        settled = True
        for i in range(n):
            num = _poly(coeffs, z[i])
            den = (1.0, 0.0)
            for j in range(n):
                if j != i:
                    den = _cmul(den, (z[i][0] - z[j][0], z[i][1] - z[j][1]))
            step = _cdiv(num, den)
            z[i] = (z[i][0] - step[0], z[i][1] - step[1])
            if abs(step[0]) + abs(step[1]) > TOLERANCE * (1.0 + abs(z[i][0]) + abs(z[i][1])):
                settled = False
        if settled:
            break
    return z


def _poly(coeffs, x):
    value = (coeffs[0], 0.0)
    for c in coeffs[1:]:
        value = _cmul(value, x)
        value = (value[0] + c, value[1])
    return value


def _cmul(a, b):
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def _cdiv(a, b):
    d = b[0] * b[0] + b[1] * b[1]
    if d == 0.0:
        return (0.0, 0.0)
    return ((a[0] * b[0] + a[1] * b[1]) / d, (a[1] * b[0] - a[0] * b[1]) / d)


def _cpow(a, k):
    out = (1.0, 0.0)
    for _ in range(k):
        out = _cmul(out, a)
    return out


def _modulus2(z):
    return z[0] * z[0] + z[1] * z[1]


def _numbers(values):
    return ", ".join("%.6g" % v for v in values)

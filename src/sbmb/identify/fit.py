"""The grey-box fit: multiple shooting on the nonlinear ODE (sbmb.identify.model), scipy least_squares.

Each record's samples are cut into short segments (the lean is unstable: integrated from one initial
state over a whole record its error would grow as e^(7 t)); every segment starts from a state of its
own, fitted with the model's parameters, and a continuity residual ties its end to the next one's
start. Residuals, each divided by its signal's noise (estimated by a first pass):

- the roll gyro against the model's lean rate (`gyro_boxcar`: against its mean over the period before
  the sample, for an IMU whose reads average the FIFO's samples); the gyro's samples lag the loop's tick
  by "imu_delay_s" (the IMU's filter, its sample instants, the bus): the timeline of a balancing record;
- the encoder's angle (whole counts, read at the tick) against the model's wheel angle, from the
  segment's first sample;
- continuity of (lean, lean rate, wheel speed) between consecutive segments.

The input (the motor's terminal voltage of each loop period) takes effect "input_delay_s" after the
loop's tick (the IMU read, the computation, the PWM's next period, the current's lag). The Jacobian is
by forward differences, every perturbation integrated in one vectorized pass (a segment's residuals
depend only on its own initial state and the model's parameters); it is sparse (each segment's rows
touch its own states, the next one's and the model's parameters), and the solver (Levenberg-Marquardt)
factors its normal matrix by sparse LU. The covariance is the cluster-robust one at the solution
(`_covariance`: residuals correlated in time count as the fewer independent stretches they are), never
below s^2 (J^T J)^-1; the cross-validation on data the fit never saw checks the model (`residual_rms`).
"""

import copy
import math

import numpy as np

from sbmb.identify.model import simulate, wheel_acceleration

SEGMENT_S = {"balance": 0.5, "wheel": 1.0}   # length of the shooting segments [s]; a drop: one segment
MODES = {"wheel": "held", "balance": "free", "drop": "open", "locked-drop": "locked"}  # sbmb.identify.model
MAX_DELAY_PERIODS = 3.0                      # delays are fitted within 0..this many loop periods
# Continuity's tolerance (lean [rad], lean rate [rad/s], the wheel's absolute speed w + lean rate [rad/s]):
# what an unmodelled disturbance changes over a segment. A push on the frame moves its lean rate; the
# wheel's absolute speed only changes with the motor's torque and friction, which the model has.
CONTINUITY_SIGMA = {"lean": 2e-4, "rate": 2e-3, "w": 2e-3}
FIRST_SIGMA = {"gyro": 2e-3, "encoder": 5e-3}  # first pass's noise guesses [rad/s], [rad]
MIN_SIGMA = {"gyro": 1e-5, "encoder": 1e-4}
STATE_STEP = {"lean": 1e-7, "rate": 1e-6, "w": 1e-5}  # finite-difference steps of the segments' states
SLOTS = {"held": ("w",), "free": ("lean", "rate", "w"), "open": ("lean", "rate", "w"),
         "locked": ("lean", "rate")}
DELAYS = ("input_delay_s", "imu_delay_s")
CLUSTER_S = 5.0                                # the covariance's clusters: stretches of this length [s]
HORIZONS_S = (15.0, 40.0)                      # the fit's first stages: the records' first seconds
MAX_EVALUATIONS = 300


class Segments:
    """One record's samples (those of `mask`) cut into segments of n samples that share their ends (a
    drop's fall: one segment); `u`: the record's input [V] per loop period; what the fit compares: gyro
    [rad/s] (`gyro_boxcar`: as the period's mean rate), encoder [rad]. `mode` (sbmb.identify.model):
    what the bike did; `slots`: each segment's fitted initial state (the wheel's speed w, the lean and its
    rate, as the mode has them)."""

    def __init__(self, record, mask, u, segment_s=None, gyro_boxcar=False):
        self.kind = record.kind
        self.mode = MODES[record.kind]
        self.slots = SLOTS[self.mode]
        self.gyro_boxcar = gyro_boxcar
        self.held = self.mode == "held"
        self.period_s = record.period_s
        runs_found = _runs(np.flatnonzero(mask))
        if segment_s is None and record.kind not in SEGMENT_S:
            n = max([len(run) for run in runs_found] + [0])
        else:
            n = int(round((segment_s or SEGMENT_S[record.kind]) / record.period_s)) + 1
        n = max(3, n)
        self.u = np.asarray(u, dtype=float)
        starts, runs = [], []
        for run in runs_found:
            first = len(starts)
            k = run[0]
            while k + n - 1 <= run[-1]:
                starts.append(k)
                k += n - 1
            if len(starts) > first:
                runs.append((first, len(starts)))
        if not starts:
            raise ValueError("no segment of %d samples in the %s record" % (n, record.kind))
        self.n = n
        self.index = np.array(starts)[:, None] + np.arange(n)[None, :]
        self.continues = np.zeros(len(starts), dtype=bool)  # segment i's end is segment i + 1's start
        for first, end in runs:
            self.continues[first:end - 1] = True
        self.gyro = None if self.held else record.rate_rad_s[self.index]
        self.encoder = None if record.encoder_rad is None else record.encoder_rad[self.index]
        first = self.index[:, 0]
        self._lean0, self._rate0 = record.lean_rad[first], record.rate_rad_s[first]
        self._rate = record.rate_rad_s
        self._encoder = record.encoder_rad
        self._encoder_speed = (None if record.encoder_rad is None
                               else np.gradient(record.encoder_rad, record.period_s))
        self.continuity_sigma = np.array([CONTINUITY_SIGMA[slot] for slot in self.slots])
        self.state_step = [STATE_STEP[slot] for slot in self.slots]

    def start(self, groups):
        """Initial guesses of the segments' states (S, k): lean and rate as measured, the wheel speed
        from the encoder or, without one, from the wheel's absolute speed W integrated with `groups`
        from the record's start (the wheel at rest when it was armed or let go; W' = g U - D w - s tanh(w /
        w0), the motor's drive and braking none while it is off)."""
        if self._encoder_speed is not None:
            wheel = self._encoder_speed
        else:
            wheel = self._rate * 0.0
            big_w = 0.0
            driven = self.mode != "open"
            for k in range(len(wheel)):
                wheel[k] = big_w - self._rate[k]
                if driven:
                    big_w += float(wheel_acceleration(groups, wheel[k], self.u[k])) * self.period_s
        first = self.index[:, 0]
        columns = {"lean": self._lean0, "rate": self._rate0, "w": wheel[first]}
        return np.column_stack([columns[slot] for slot in self.slots])

    @property
    def count(self):
        return self.index.shape[0]

    def first_seconds(self, horizon_s):
        """A copy with the segments that end within horizon_s of the record's start (None: none do)."""
        keep = int(np.count_nonzero(self.index[:, -1] * self.period_s <= horizon_s))
        if keep == 0:
            return None
        part = copy.copy(self)
        part.index = self.index[:keep]
        part.continues = self.continues[:keep].copy()
        part.continues[-1] = False
        part.gyro = None if self.gyro is None else self.gyro[:keep]
        part.encoder = None if self.encoder is None else self.encoder[:keep]
        part._lean0, part._rate0 = self._lean0[:keep], self._rate0[:keep]
        return part

    @property
    def states(self):
        return len(self.slots)

    def initial(self, x):
        """simulate's (lean, rate, w, angle) from the segments' states x (S, k)."""
        zero = np.zeros(len(x))
        if self.mode == "held":
            return (zero, zero, x[:, 0], zero)
        if self.mode == "locked":
            return (x[:, 0], x[:, 1], zero, zero)
        return (x[:, 0], x[:, 1], x[:, 2], zero)

    def ends(self, lean, rate, w):
        """What continuity compares at the segments' ends (S, k): the wheel's absolute speed w + rate in
        place of w when the frame moves (a push changes the lean rate, not W)."""
        if self.mode == "held":
            return np.column_stack([w[:, -1]])
        if self.mode == "locked":
            return np.column_stack([lean[:, -1], rate[:, -1]])
        return np.column_stack([lean[:, -1], rate[:, -1], w[:, -1] + rate[:, -1]])

    def continued(self, x):
        """The same quantities from segments' initial states x (S, k)."""
        if self.mode in ("free", "open"):
            return np.column_stack([x[:, 0], x[:, 1], x[:, 2] + x[:, 1]])
        return x

    @property
    def rows(self):
        """Measurement residuals per segment."""
        gyro = self.n - 1 if self.gyro_boxcar else self.n
        return (0 if self.gyro is None else gyro) + (0 if self.encoder is None else self.n - 1)

    def inputs(self, delay_s):
        """(u_before, u_after, switch_s): each period's input until the switch and after it."""
        m = int(math.floor(delay_s / self.period_s + 1e-12))
        k = self.index[:, :-1]
        return (self.u[np.clip(k - m - 1, 0, None)], self.u[np.clip(k - m, 0, None)],
                delay_s - m * self.period_s)

    def input_delay_s(self, delays):
        """The input's delay on this record's timeline: the loop's tick on a held wheel (the encoder is
        read then), the gyro's sample while balancing (the gyro lags the tick by imu_delay_s)."""
        return delays["input_delay_s"] + (0.0 if self.held else delays["imu_delay_s"])

    def measured_angle(self, imu_delay_s):
        """The encoder's angle (S, n - 1) from each segment's first sample, on this record's timeline:
        balancing, the model's sample j is the gyro's, imu_delay_s before the tick the encoder was read
        at (linear interpolation in the record's whole-count angles)."""
        if self.held or imu_delay_s == 0.0:
            angle = self.encoder
        else:
            at = np.clip(self.index - imu_delay_s / self.period_s, 0.0, None)
            angle = np.interp(at, np.arange(len(self._encoder)), self._encoder)
        return (angle - angle[:, :1])[:, 1:]

    def evaluate(self, copies, sigma):
        """Each copy (groups, delays, states (S, k)) integrated in one pass: (weighted measurement
        residuals (C, S, rows), segment ends (C, S, k))."""
        s_count = self.count
        groups = {name: np.repeat([g[name] for g, _, _ in copies], s_count) for name in copies[0][0]}
        before, after, switch = [], [], []
        for _, d, _ in copies:
            b, a, sw = self.inputs(self.input_delay_s(d))
            before.append(b)
            after.append(a)
            switch.append(np.full(s_count, sw))
        x = np.vstack([x for _, _, x in copies])
        lean, rate, w, angle = simulate(groups, self.initial(x), np.vstack(before), np.vstack(after),
                                        np.concatenate(switch), self.period_s, self.mode)
        blocks = []
        if self.gyro is not None:
            if self.gyro_boxcar:  # the mean rate over the period before each sample
                blocks.append((np.diff(lean,
                                       axis=1) / self.period_s - np.tile(self.gyro[:, 1:], (len(copies), 1)))
                              / sigma["gyro"])
            else:
                blocks.append((rate - np.tile(self.gyro, (len(copies), 1))) / sigma["gyro"])
        if self.encoder is not None:
            measured = np.vstack([self.measured_angle(d["imu_delay_s"]) for _, d, _ in copies])
            blocks.append(((angle - angle[:, :1])[:, 1:] - measured) / sigma["encoder"])
        ends = self.ends(lean, rate, w)
        c = len(copies)
        return np.hstack(blocks).reshape(c, s_count, -1), ends.reshape(c, s_count, self.states)

    def unweighted(self, measured_rows, sigma):
        """{"gyro": ..., "encoder": ...} residual arrays from one copy's weighted rows (S, rows)."""
        out, col = {}, 0
        if self.gyro is not None:
            col = self.n - 1 if self.gyro_boxcar else self.n
            out["gyro"] = measured_rows[:, :col].ravel() * sigma["gyro"]
        if self.encoder is not None:
            out["encoder"] = measured_rows[:, col:].ravel() * sigma["encoder"]
        return out


def _runs(indices):
    """Contiguous runs of sorted indices."""
    if len(indices) == 0:
        return []
    return np.split(indices, np.flatnonzero(np.diff(indices) != 1) + 1)


class Problem:
    """The least-squares problem over several records' segments. Parameters: the free groups and the
    delays the data can tell, then every segment's initial state. `prior_spread`: each free group also
    has a residual (value - start) / (prior_spread x start), a weak belief in the start (the believed
    bike) that keeps a group the data hardly fix near it, with an honest spread, instead of wandering."""

    def __init__(self, segments, start_groups, free, fixed_delays=None, prior_spread=None, prior_centre=None,
                 start_delays=None):
        self.segments = segments
        self.start_groups = dict(start_groups)
        self.free = list(free)
        centre = prior_centre or start_groups
        self.prior_centre = np.array([centre[g] for g in self.free])
        self.prior_sigma = None if prior_spread is None else \
            np.array([prior_spread * max(abs(centre[g]), 1e-12) for g in self.free])
        self.start_delays = start_delays or {}
        has_gyro = any(s.gyro is not None for s in segments)
        has_encoder = any(s.encoder is not None for s in segments)
        # The gyro's lag behind the tick shows only beside the encoder (read at the tick); without one
        # it is one with the input's delay.
        fixed = {} if has_gyro and has_encoder else {"imu_delay_s": 0.0}
        fixed.update(fixed_delays or {})
        self.fixed_delays = fixed
        self.delays = [d for d in DELAYS if d not in fixed]
        self.global_names = self.free + self.delays
        self.sigma = dict(FIRST_SIGMA)
        self.offsets = []
        n = len(self.global_names)
        for s in segments:
            self.offsets.append(n)
            n += s.count * s.states
        self.size = n

    def unpack(self, p):
        groups = dict(self.start_groups)
        for i, name in enumerate(self.free):
            groups[name] = float(p[i])
        delays = dict.fromkeys(DELAYS, 0.0)
        delays.update(self.fixed_delays)
        for i, name in enumerate(self.delays):
            delays[name] = float(p[len(self.free) + i])
        return groups, delays

    def fitted_states(self, p, set_indices):
        """{(set index, first sample): state} of p's segments, for a larger problem whose sets
        set_indices (in order) are this one's."""
        out = {}
        for i, s in enumerate(self.segments):
            x = self.states(p, i)
            for j, first in enumerate(s.index[:, 0]):
                out[(set_indices[i], first)] = x[j].copy()
        return out

    def states(self, p, i):
        s, off = self.segments[i], self.offsets[i]
        return p[off:off + s.count * s.states].reshape(s.count, s.states)

    def start_vector(self, fitted=None):
        """The parameters to start from: the start groups and delays; each segment's state from
        `fitted` ({(set index, first sample): state}, segments fitted before) or else `Segments.start`."""
        p = [self.start_groups[name] for name in self.free]
        p += [self.start_delays.get(name, 0.5 * self.segments[0].period_s) for name in self.delays]
        for i, s in enumerate(self.segments):
            x = s.start(self.start_groups)
            for j, first in enumerate(s.index[:, 0]):
                if fitted is not None and (i, first) in fitted:
                    x[j] = fitted[(i, first)]
            p += list(x.ravel())
        lo, hi = self.bounds()
        return np.clip(np.array(p, dtype=float), lo, hi)

    def bounds(self):
        lo, hi = np.full(self.size, -np.inf), np.full(self.size, np.inf)
        n = len(self.global_names)
        lo[:n] = 0.0
        for i, name in enumerate(self.global_names):
            if name in DELAYS:
                hi[i] = MAX_DELAY_PERIODS * self.segments[0].period_s
        return lo, hi

    def _global_steps(self, p):
        steps = []
        for i, name in enumerate(self.global_names):
            if name in DELAYS:
                steps.append(1e-7)
            else:
                steps.append(1e-6 * max(abs(p[i]), 1e-3 * abs(self.start_groups[name]), 1e-9))
        return steps

    def _evaluate(self, p, with_perturbations):
        """Per segment set: (measured (C, S, rows), ends (C, S, k)); copy 0 is p itself, then one per
        global parameter, then one per state slot (every segment's slot moved at once)."""
        groups, delays = self.unpack(p)
        steps = self._global_steps(p) if with_perturbations else []
        out = []
        for i, s in enumerate(self.segments):
            x = self.states(p, i)
            copies = [(groups, delays, x)]
            for j, h in enumerate(steps):
                q = p.copy()
                q[j] += h
                g, d = self.unpack(q)
                copies.append((g, d, x))
            if with_perturbations:
                for k in range(s.states):
                    moved = x.copy()
                    moved[:, k] += s.state_step[k]
                    copies.append((groups, delays, moved))
            out.append(s.evaluate(copies, self.sigma))
        return out, steps

    def residuals(self, p):
        evaluated, _ = self._evaluate(p, False)
        measured = [m[0].ravel() for m, _ in evaluated]
        continuity = [self._continuity(e[0], self.states(p, i), i) for i, (_, e) in enumerate(evaluated)]
        return np.concatenate(measured + continuity + self._prior(p))

    def row_clusters(self):
        """The cluster of each residual row (residuals, jacobian): the CLUSTER_S stretch of its record
        its segment starts in, numbered across the records; -1 for the prior's rows."""
        measured, continuity, first = [], [], 0
        for s in self.segments:
            starts = s.index[:, 0] * s.period_s
            cluster = np.floor((starts - starts[0]) / CLUSTER_S).astype(int)
            measured.append(np.repeat(first + cluster, s.rows))
            continuity.append(np.repeat(first + cluster[np.flatnonzero(s.continues[:-1])], s.states))
            first += int(cluster.max()) + 1
        prior = [np.full(len(self.free), -1)] if self.prior_sigma is not None else []
        return np.concatenate(measured + continuity + prior)

    def _prior(self, p):
        if self.prior_sigma is None:
            return []
        return [(p[:len(self.free)] - self.prior_centre) / self.prior_sigma]

    def _continuity(self, ends, x, i):
        s = self.segments[i]
        return ((ends[:-1] - s.continued(x[1:])) / s.continuity_sigma)[s.continues[:-1]].ravel()

    def jacobian(self, p):
        from scipy.sparse import coo_matrix

        evaluated, steps = self._evaluate(p, True)
        n_global = len(self.global_names)
        rows, cols, vals = [], [], []
        row = 0
        for i, (s, (m, _)) in enumerate(zip(self.segments, evaluated)):
            r = s.rows
            seg_rows = row + np.arange(s.count * r).reshape(s.count, r)
            for j, h in enumerate(steps):
                rows.append(seg_rows.ravel())
                cols.append(np.full(seg_rows.size, j))
                vals.append(((m[1 + j] - m[0]) / h).ravel())
            for k in range(s.states):
                h = s.state_step[k]
                rows.append(seg_rows.ravel())
                cols.append(np.repeat(self.offsets[i] + np.arange(s.count) * s.states + k, r))
                vals.append(((m[1 + n_global + k] - m[0]) / h).ravel())
            row += s.count * r
        for i, (s, (_, e)) in enumerate(zip(self.segments, evaluated)):
            which = np.flatnonzero(s.continues[:-1])
            k = s.states
            seg_rows = row + np.arange(len(which) * k).reshape(len(which), k)
            sig = s.continuity_sigma
            for j, h in enumerate(steps):
                rows.append(seg_rows.ravel())
                cols.append(np.full(seg_rows.size, j))
                vals.append(((e[1 + j][which] - e[0][which]) / h / sig).ravel())
            base = self.offsets[i] + which * k
            for q in range(k):  # d end(i) / d x(i)[slot]
                h = s.state_step[q]
                rows.append(seg_rows.ravel())
                cols.append(np.repeat(base + q, k))
                vals.append(((e[1 + n_global + q][which] - e[0][which]) / h / sig).ravel())
            rows.append(seg_rows.ravel())  # d (- compared(x(i + 1))) / d x(i + 1): the diagonal ...
            cols.append((base[:, None] + k + np.arange(k)[None, :]).ravel())
            vals.append(np.tile(-1.0 / sig, len(which)))
            if s.mode in ("free", "open"):  # ... and the wheel's absolute speed w + rate on the rate
                rows.append(seg_rows[:, 2])
                cols.append(base + k + 1)
                vals.append(np.full(len(which), -1.0 / sig[2]))
            row += len(which) * k
        if self.prior_sigma is not None:
            count = len(self.free)
            rows.append(row + np.arange(count))
            cols.append(np.arange(count))
            vals.append(1.0 / self.prior_sigma)
            row += count
        return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(row, self.size)).tocsr()

    def simulated(self, p):
        """Per segment set: (sample indices (S, n), lean, rate, w), each (S, n), at p."""
        groups, delays = self.unpack(p)
        out = []
        for i, s in enumerate(self.segments):
            x = self.states(p, i)
            before, after, switch = s.inputs(s.input_delay_s(delays))
            lean, rate, w, _ = simulate(groups, s.initial(x), before, after, switch, s.period_s, s.mode)
            out.append((s.index, lean, rate, w))
        return out

    def parts(self, p):
        """{signal: unweighted residuals} (continuity: in units of its tolerance)."""
        evaluated, _ = self._evaluate(p, False)
        out = {"gyro": [], "encoder": [], "continuity": []}
        for i, (s, (m, e)) in enumerate(zip(self.segments, evaluated)):
            for key, values in s.unweighted(m[0], self.sigma).items():
                out[key].append(values)
            out["continuity"].append(self._continuity(e[0], self.states(p, i), i))
        return {k: np.concatenate(v) for k, v in out.items() if v and sum(len(a) for a in v)}


class FitResult:
    """groups and delays with their standard deviations (std), the residual RMS per signal, the
    solver's report."""

    def __init__(self, problem, p, cov, solver):
        self.problem = problem
        self.p = p
        self.groups, self.delays = problem.unpack(p)
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        self.cov = cov
        self.std = {name: float(std[i]) for i, name in enumerate(problem.global_names)}
        parts = problem.parts(p)
        self.rms = {k: float(np.sqrt(np.mean(v ** 2))) for k, v in parts.items()}
        self.samples = {k: int(len(v)) for k, v in parts.items()}
        self.solver = solver


class Solution:
    """What the solver found: x, the residuals `fun` and the sparse Jacobian `jac` there, cost (half the
    squared residuals' sum), status (1 converged, 0 the evaluation budget ran out), message, nfev."""

    def __init__(self, x, fun, jac, status, message, nfev):
        self.x, self.fun, self.jac = x, fun, jac
        self.cost = 0.5 * float(fun @ fun)
        self.status, self.message, self.nfev = status, message, nfev


def _normal_solve(matrix, rhs):
    """matrix^-1 rhs by sparse LU (the normal matrix: the segments' states chained block by block, the
    model's parameters a dense border: LU's fill-in stays small)."""
    from scipy.sparse.linalg import splu

    return splu(matrix.tocsc()).solve(rhs)


def _solve(problem, p, tight):
    """Levenberg-Marquardt with Marquardt's scaling, the steps projected into the bounds: each step one
    sparse LU of J^T J + lambda diag(J^T J), linear in the number of segments (a dense solver's SVD
    grows with their square). Stops when a step changes the cost by less than `tol` of it and moves no
    parameter by more than `tol` of its scale, or after MAX_EVALUATIONS residual evaluations."""
    from scipy.sparse import diags

    tol = 1e-10 if tight else 1e-6
    lo, hi = problem.bounds()
    p = np.clip(np.asarray(p, dtype=float), lo, hi)
    fun = problem.residuals(p)
    cost = 0.5 * float(fun @ fun)
    jac = problem.jacobian(p)
    damping, evaluations = 1e-3, 1
    status, message = 0, "the evaluation budget ran out"
    while evaluations < MAX_EVALUATIONS:
        normal = (jac.T @ jac).tocsr()
        gradient = jac.T @ fun
        scale = np.maximum(normal.diagonal(), 1e-30)
        accepted = False
        while evaluations < MAX_EVALUATIONS and damping < 1e16:
            step = -_normal_solve(normal + diags(damping * scale), gradient)
            q = np.clip(p + step, lo, hi)
            trial = problem.residuals(q)
            evaluations += 1
            trial_cost = 0.5 * float(trial @ trial)
            if np.isfinite(trial_cost) and trial_cost <= cost:
                accepted = True
                break
            damping *= 4.0
        if not accepted:
            status, message = 1, "no step lowers the cost"
            break
        moved = np.abs(q - p) <= tol * (np.abs(p) + np.sqrt(1.0 / scale))
        change = cost - trial_cost
        p, fun, cost = q, trial, trial_cost
        jac = problem.jacobian(p)
        damping = max(damping / 3.0, 1e-12)
        if change <= tol * cost and moved.all():
            status, message = 1, "converged"
            break
    return Solution(p, fun, jac, status, message, evaluations)


def fit(segments, start_groups, free, fixed_delays=None, prior_spread=None):
    """Least squares from `start_groups` (the believed values) over the `free` groups and the delays.
    First over the records' first HORIZONS_S, growing: the wheel's speed, which nothing measures without
    an encoder, starts each new stretch from the groups fitted so far (from the believed ones, far into a
    record, its sign at the static friction's steps would be wrong and the solver stuck); then a pass over
    everything estimates each signal's noise, the last weighs the signals by it."""
    groups, delays, fitted = dict(start_groups), {}, None
    for horizon_s in HORIZONS_S:
        parts = [(i, s.first_seconds(horizon_s)) for i, s in enumerate(segments)]
        parts = [(i, part) for i, part in parts if part is not None]
        if not parts or sum(part.count for _, part in parts) == sum(s.count for s in segments):
            break
        problem = Problem([part for _, part in parts], groups, free, fixed_delays, prior_spread, start_groups,
                          delays)
        indices = [i for i, _ in parts]
        sol = _solve(problem, problem.start_vector(_renumbered(fitted, indices)), False)
        groups, delays = problem.unpack(sol.x)
        fitted = problem.fitted_states(sol.x, indices)
    problem = Problem(segments, groups, free, fixed_delays, prior_spread, start_groups, delays)
    sol = _solve(problem, problem.start_vector(fitted), False)
    parts = problem.parts(sol.x)
    for key in ("gyro", "encoder"):
        if key in parts:
            problem.sigma[key] = max(float(np.sqrt(np.mean(parts[key] ** 2))), MIN_SIGMA[key])
    sol = _solve(problem, sol.x, True)
    cov = _covariance(problem, sol.jac, sol.fun)
    return FitResult(problem, sol.x, cov, {"status": int(sol.status), "message": sol.message,
                                           "evaluations": int(sol.nfev), "cost": float(sol.cost)})


def _renumbered(fitted, indices):
    """fitted ({(set index, first sample): state}) keyed by the position of each set index in indices."""
    if fitted is None:
        return None
    where = {index: k for k, index in enumerate(indices)}
    return {(where[i], first): x for (i, first), x in fitted.items() if i in where}


def _covariance(problem, jac, residuals):
    """The globals' covariance: the cluster-robust ("sandwich") estimate X^T (sum_c s_c s_c^T) X, with
    X = (J^T J)^-1 restricted to the globals' columns and s_c = J_c^T r_c the score of cluster c (a
    CLUSTER_S stretch of one record): residuals that are correlated in time (model errors, the
    estimator's bias correction wandering) count as the fewer independent pieces they are; never below
    the classical s^2 (J^T J)^-1 (a parameter whose robust variance comes out smaller is scaled up to
    it). The weak prior's rows add their information, not their residuals, to the middle of the
    sandwich: a group the data do not touch comes out with the prior's spread, never a zero. A tiny ridge
    keeps the inverse finite: a direction the data do not fix shows up as a huge variance, not a failure."""
    from scipy.sparse import diags

    n_global = len(problem.global_names)
    normal = (jac.T @ jac).tocsr()
    n = normal.shape[0]
    ridge = 1e-12 * max(float(normal.diagonal().max()), 1e-30)
    rhs = np.zeros((n, n_global))
    rhs[np.arange(n_global), np.arange(n_global)] = 1.0
    x = _normal_solve(normal + diags(np.full(n, ridge)), rhs)  # (n, n_global)
    dof = max(len(residuals) - n, 1)
    classical = x[:n_global] * (float(residuals @ residuals) / dof)
    clusters = problem.row_clusters()
    data = clusters >= 0
    count = int(clusters.max()) + 1 if data.any() else 0
    if count < 2:
        return classical
    scores = np.zeros((count, n_global))
    weights = jac @ x
    np.add.at(scores, clusters[data], weights[data] * residuals[data, None])
    prior = weights[~data]  # the prior's information, X^T J_p^T J_p X: a group no data touch keeps its spread
    robust = scores.T @ scores * (count / (count - 1.0)) + prior.T @ prior
    scale = np.sqrt(np.maximum(np.diag(classical), 1e-300) / np.maximum(np.diag(robust), 1e-300))
    scale = np.maximum(scale, 1.0)
    return robust * scale[:, None] * scale[None, :]


def fit_states(segments, groups, delays, sigma=None):
    """(problem, solution) with the model fixed (`groups`, `delays`), only the segments' initial states
    fitted: how well a model explains data it was not fitted to."""
    problem = Problem(segments, groups, [], fixed_delays={k: delays.get(k, 0.0) for k in DELAYS})
    if sigma:
        problem.sigma.update(sigma)
    return problem, _solve(problem, problem.start_vector(), True).x


def residual_rms(segments, groups, delays, sigma=None):
    """RMS of each measured signal's residuals with the model fixed (fit_states)."""
    problem, p = fit_states(segments, groups, delays, sigma)
    return {k: float(np.sqrt(np.mean(v ** 2))) for k, v in problem.parts(p).items() if k != "continuity"}

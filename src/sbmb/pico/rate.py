"""The loop rate a Pico runs (desk side, CPython): the pico board file's `[loop] rate_hz` (or an override),
the bike configuration with its loop at that rate, gains for it and the IMU's sample rate capped to it.
`sbmb pico bundle`, `sbmb pico sim` and `sbmb pico faults` all take their bundle's run from `prepare`.

`[loop]` is read here only: the bundle's bike.json carries the rate to the Pico (its loop's period, and
what the gains are checked against there), and board.json leaves the section out, so the Pico reads and
keeps nothing it would not use.

The gains: a `--gains` file must have been designed for that rate (its "model" records the loop rate it
was designed at); without one they are designed here (python-control, a few seconds, once per process
for each model), or the shipped ones when they were designed for this configuration at this rate.
"""

import json

from sbmb.errors import ConfigError, UserError

LOOP = {"rate_hz": 20.0}  # a pico board file's [loop] where it says nothing (boards/pico.toml says why)
RATE_HZ = (1.0, 1000.0)  # at most the MPU-9250's 1 kHz sample rate
SAMPLES_PER_PERIOD = 4  # the IMU's samples a period at most: the FIFO read's work per period as at 100 Hz
_DESIGNED = {}  # model fingerprint (JSON) -> gains designed in this process


class PicoRun:
    """What a bundle runs: `params` (the loop at `rate_hz`), `gains` (checked for that model), `board`
    (the board file as loaded, without [loop], its `[imu] sample_rate_hz` as the Pico runs it) and its
    `sections` (sbmb.hal.pico_sections, defaults filled in)."""

    def __init__(self, params, gains, board, sections):
        self.params = params
        self.gains = gains
        self.board = board
        self.sections = sections

    @property
    def rate_hz(self):
        return self.params.loop.rate_hz


def imu_sample_rate_hz(board_hz, rate_hz):
    """The board's IMU sample rate, at most SAMPLES_PER_PERIOD a period, as the MPU-9250's SMPLRT_DIV
    gives it (1 kHz / n)."""
    cap = min(board_hz, SAMPLES_PER_PERIOD * rate_hz)
    rates = [1000 // n for n in range(1, 257) if 1000 % n == 0 and 1000 // n <= cap]
    return rates[0] if rates else 4


def read_board(board="pico"):
    """(the board file as loaded without its [loop], its sections, its [loop] rate_hz) of a pico board
    file; UserError for another board, ConfigError naming the file, section and key for a bad value."""
    from sbmb.boards import load_board_config
    from sbmb.checks import number
    from sbmb.hal.pico_board import read_sections

    config = load_board_config(board)
    where = config["_path"]
    if config.get("factory") != "sbmb.hal.pico_board:open_pico_board":
        raise UserError("%s is not a pico board file (factory = %r)" % (where, config.get("factory")))
    loop = config.pop("loop", {})
    if not isinstance(loop, dict):
        raise ConfigError("%s: [loop] must be a table" % where)
    for key in loop:
        if key not in LOOP:
            raise ConfigError("%s: [loop] unknown key %r; known: %s" % (where, key, ", ".join(sorted(LOOP))))
    rate_hz = number(loop.get("rate_hz", LOOP["rate_hz"]), "%s: [loop] rate_hz" % where, *RATE_HZ)
    return config, read_sections(config), rate_hz


def prepare(config=None, gains=None, board="pico", rate_hz=None, params=None):
    """The PicoRun of a bundle: the configuration `config` (or `params`, already loaded) with its loop at
    `rate_hz` (default: the board file's `[loop] rate_hz`), the gains file `gains` (refused when designed
    for another rate or model) or gains designed for it, the board file with its IMU's sample rate at
    most SAMPLES_PER_PERIOD a period."""
    from sbmb.hal.pico_board import read_sections
    from sbmb.params import load_params

    board_config, sections, board_hz = read_board(board)
    source = "[loop] rate_hz in %s" % board_config["_path"]
    if rate_hz is None:
        rate_hz = board_hz
    else:
        source = "--rate-hz"
        if not RATE_HZ[0] <= rate_hz <= RATE_HZ[1]:
            raise UserError("--rate-hz %g: expected %g ... %g" % ((rate_hz,) + RATE_HZ))
    params = load_params(config) if params is None else params
    params = params.replace(loop__rate_hz=float(rate_hz))  # within RATE_HZ: within the configuration's range
    imu = dict(board_config.get("imu", {}))
    imu["sample_rate_hz"] = imu_sample_rate_hz(sections["imu"]["sample_rate_hz"], params.loop.rate_hz)
    board_config = dict(board_config, imu=imu)
    return PicoRun(params, _gains(params, gains, source), board_config, read_sections(board_config))


def _gains(params, path, source):
    from sbmb.control.gains import gains_for_run, load_gains

    if path is None:
        return designed_gains(params)
    designed_hz = load_gains(path)["model"].get("loop.rate_hz")
    if designed_hz is not None and designed_hz != params.loop.rate_hz:
        raise UserError("%s: gains designed for a %s Hz loop, the Pico runs %g Hz (%s): design them at that "
                        "rate (sbmb design --rate-hz %g, with --config for your bike), or leave out --gains"
                        % (path, _hz(designed_hz), params.loop.rate_hz, source, params.loop.rate_hz))
    return gains_for_run(params, path)


def _hz(value):
    return "%g" % value if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)


def designed_gains(params):
    """Gains for this configuration's model: the shipped ones when they fit it, else designed here (once
    per process for each model: the design is deterministic)."""
    from sbmb.control.gain_design import gains_for
    from sbmb.control.gains import model_fingerprint

    key = json.dumps(model_fingerprint(params), sort_keys=True)
    if key not in _DESIGNED:
        _DESIGNED[key] = gains_for(params)
    return json.loads(json.dumps(_DESIGNED[key]))  # a copy: callers may change theirs (nan gains)

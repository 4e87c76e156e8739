"""What `sbmb run` adds to the balancing loop to tune and watch it.

Always: the controller's tunables with the overlay file and the line protocol on the RC link. The
overlay is the one the run names (`--tunables PATH`), else the one beside the bike configuration it
tunes (`--config bikes/mine.toml`: `bikes/mine.tunables.toml`); none with `--tunables none` or the
shipped configuration. It is applied at start when it exists, and the run prints its path and every
value it changes; nothing is read from the working directory unless named. Every change swapped in
is noted in the loop's telemetry row (`param_change`); `start_settings()` is what the log's metadata
records of the tunables at the start. With `--live HOST:PORT`: a `TelemetryFeed` among the loop's
sinks and the web server, with arming through the supervisor; the page's URL with the token
(sbmb.live.token) is printed, and a warning when the address is reachable from other machines.
"""

import logging
import os

from sbmb.core.tunables import fmt, same
from sbmb.errors import UserError
from sbmb.live import line_commands
from sbmb.live.registry import controller_tunables
from sbmb.live.tuning import Tuner

log = logging.getLogger(__name__)

DEFAULT_LIVE = "127.0.0.1:8765"
NO_OVERLAY = "none"
OVERLAY_SUFFIX = ".tunables.toml"


def overlay_path(tunables_arg, config_path):
    """The run's overlay file: `--tunables PATH` as named (None for "none"), else beside `--config`
    (its name with .tunables.toml for .toml), else None (the shipped configuration has no overlay)."""
    if tunables_arg is not None:
        return None if tunables_arg == NO_OVERLAY else tunables_arg
    if config_path is None:
        return None
    root, ext = os.path.splitext(config_path)
    return (root if ext.lower() == ".toml" else config_path) + OVERLAY_SUFFIX


DEFAULT_CLIENTS = 4


def add_live_arguments(parser):
    """--live-token and --live-clients, for every command with --live."""
    parser.add_argument("--live-token", choices=("keep", "new"), default="keep",
                        help="the live view's token: keep the one saved in ~/.config/sbmb/live-token (made "
                        "when absent; a bookmark of the page keeps working) or make a new one (default keep)")
    parser.add_argument("--live-clients", type=_clients, default=DEFAULT_CLIENTS, metavar="N",
                        help="WebSocket clients the live view streams to at once; the next gets 503 (default "
                        "%d)"
                        % DEFAULT_CLIENTS)


def _clients(text):
    import argparse

    if not text.isdigit() or not 1 <= int(text) <= 1000:
        raise argparse.ArgumentTypeError("expected a number of clients 1 ... 1000, got %r" % text)
    return int(text)


def start_server(host, port, feed, info, tuner=None, arming=None, new_token=False,
                 max_clients=DEFAULT_CLIENTS, what="live view", announce=None, rc=None):
    """The LiveServer, started, with the owner's token; prints the page's URL (the one line that shows
    the token) and, for an address other machines can reach, who can (`announce(line)`: default stdout)."""
    announce = announce or (lambda line: print(line, flush=True))
    from sbmb.live.server import LiveServer, is_loopback
    from sbmb.live.token import load_token, token_path

    server = LiveServer(host, port, feed, info, tuner, arming, load_token(new_token), max_clients, rc).start()
    announce("%s: %s" % (what, server.page_url))
    if not is_loopback(host):
        bound, port = server.address
        name = sorted(n for n in server.names if n.endswith(".local"))[:1]
        announce("%s: WARNING: listening on %s port %d: anyone on this machine's networks can reach it; the "
                 "token (kept in %s) is what keeps them from tuning and arming: share it only with who may%s"
                 % (what, bound or "every interface", port, token_path(),
                    "; from a phone: http://%s:%d/?token=..." % (name[0], port) if name else ""))
    return server


def parse_address(text):
    """(host, port) from "HOST:PORT", ":PORT" or "PORT"; UserError naming what is wrong."""
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise UserError("--live %s: expected HOST:PORT (e.g. %s), the port a number"
                        % (text, DEFAULT_LIVE)) from None
    if not 0 <= number <= 65535:
        raise UserError("--live %s: port %d is not 0...65535" % (text, number))
    return host.strip("[]") or "127.0.0.1", number


def view_info(params):
    """What the page needs of the configuration (GET /info): the loop rate and the limits it marks."""
    from sbmb.control.plant_constants import PlantConstants

    c = PlantConstants(params)
    return {"rate_hz": params.loop.rate_hz,
            "limits": {"pwm_max": c.pwm_max, "voltage_max_v": c.voltage_max_v,
                       "wheel_speed_max_rad_s": c.no_load_speed_rad_s,
                       "fall_lean_deg": params.supervisor.fall_lean_deg}}


class RunSession:
    """Built before the loop starts: `attach(balance)`, then `on_line(text, reply)` from the loop's RC
    events, `close()` at the end. `overlay_path`: the overlay file or None (no overlay); `live`: (host,
    port) or None; `info`: what /info reports; `rc`: the page's RC port (sbmb.live.rc_input.PagePort)
    behind POST /rc, or None."""

    def __init__(self, controller_name, params, overlay_path, live=None, info=None, new_token=False,
                 max_clients=DEFAULT_CLIENTS, announce=None, rc=None):
        self.controller_name = controller_name
        self.params = params
        self.overlay_path = overlay_path
        self.live = live
        self.info = info or {}
        self.new_token = new_token
        self.max_clients = max_clients
        self.announce = announce
        self.rc = rc
        self.tuner = None
        self.server = None
        self.overlay_values = {}  # {name: value} the overlay changed at start
        self.overlay_applied = False

    def attach(self, balance):
        """Tunables of balance's controller (overlay applied), and the server when --live."""
        tunables, redesign = controller_tunables(self.controller_name, balance.controller, balance.setpoint,
                                                 self.params)
        self.tuner = Tuner(tunables, balance.post, self.overlay_path, redesign, record=balance.note_change)
        if balance.ride is not None:
            reply = getattr(balance.board.commands, "reply", None)
            balance.ride.on_line = lambda text: self.on_line(text, reply)
        self._load_overlay()
        if self.live is not None:
            from sbmb.live.arming import Arming
            from sbmb.live.feed import TelemetryFeed

            feed = TelemetryFeed()
            balance.sinks.append(feed)
            self.server = start_server(self.live[0], self.live[1], feed, dict(self.info, source="live"),
                                       self.tuner,
                                       Arming(balance.request, balance.supervisor), self.new_token,
                                       self.max_clients, announce=self.announce, rc=self.rc)

    def _load_overlay(self):
        """Applies the overlay when it exists and prints its path and every value it changed."""
        path = self.overlay_path
        say = self.announce or (lambda line: print(line, flush=True))
        if path is None:
            stray = os.path.exists("tunables.toml")
            say("tunables: no overlay file%s" % (" (./tunables.toml is not applied: name it with --tunables "
                                                 "tunables.toml)" if stray else ""))
            return
        if not os.path.exists(path):
            say("tunables: overlay %s (not there yet: the configuration's values; save writes it)" % path)
            return
        tunables = self.tuner.tunables
        before = {t.name: t.applied for t in tunables}
        self.tuner.load_overlay(path)
        self.overlay_applied = True
        self.overlay_values = {t.name: t.applied for t in tunables if not same(t.applied, before[t.name])}
        lines = ["tunables: overlay %s changes %d value%s" % (path, len(self.overlay_values),
                                                            "" if len(self.overlay_values) == 1 else "s")]
        for name, value in self.overlay_values.items():
            lines.append("  %s %s -> %s %s" % (name, fmt(before[name]), fmt(value), tunables.get(name).unit))
        say("\n".join(lines))

    def start_settings(self):
        """What the log's metadata records of the tunables once the overlay is applied: every tunable's
        value (`tunables`), the controller's gains among them (`controller_settings`, the names `sbmb
        replay --set controller.KEY` uses) and the overlay (`tunables_overlay`: path, whether it was
        applied, the values it changed)."""
        values = {t.name: t.applied for t in self.tuner.tunables} if self.tuner is not None else {}
        path = self.overlay_path
        return {
            "tunables": values,
            "controller_settings": {n.split(".", 1)[1]: v for n, v in values.items()
                                    if n.startswith("controller.")},
            "tunables_overlay": {"path": os.path.abspath(path) if path else None,
                                 "applied": self.overlay_applied,
                                 "values": dict(self.overlay_values)},
        }

    def on_line(self, text, reply):
        """A text line from the RC link; reply None: the answers go to the log."""
        line_commands.execute(self.tuner, text, reply
                              or (lambda answer: log.info("line %r: %s", text, answer)))

    def close(self):
        if self.server is not None:
            self.server.stop()
        if self.tuner is not None:
            self.tuner.close()

"""`sbmb plot LOG`: draw any run, simulated or real, from its telemetry log (CSV or MCAP)."""

import os

from sbmb.logs.reader import read_log
from sbmb.logs.settings import log_params


def add_arguments(parser):
    parser.add_argument("log", metavar="LOG",
                        help="telemetry log written by sbmb sim or sbmb run (.csv or .mcap)")
    parser.add_argument("--out", metavar="PNG", help="picture to write (default: LOG with .png)")
    parser.add_argument("--config", help="bike configuration TOML, for a log that does not record its own")


def run(args):
    from sbmb.plots import plot_log

    log = read_log(args.log)
    params = log_params(log, args.config)
    out = args.out or os.path.splitext(args.log)[0] + ".png"
    meta = log.metadata
    what = ", ".join(str(meta[k]) for k in ("source", "controller", "filter") if meta.get(k))
    plot_log(log, out, params, title="%s%s" % (os.path.basename(args.log), ": " + what if what else ""))
    print("sbmb plot: %d rows, %.1f s, wrote %s"
          % (len(log.rows), log.rows[-1]["t_s"] - log.rows[0]["t_s"], out))
    return 0

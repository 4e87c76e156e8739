"""The run's settings recorded with its log, so `sbmb replay` can rebuild the same estimator and
controller: in an MCAP file as its `sbmb` metadata record, beside a CSV log as `NAME.meta.json`.
`check_metadata` refuses settings of the wrong kinds (a hand edit, a damaged file) in one line naming
the file and the key, before anything is built from them."""

import json
import os
import time

import sbmb
from sbmb.atomic import write_text_atomic
from sbmb.errors import UserError


def run_metadata(source, params, controller, estimator, gains, estimator_settings=None, board=None,
                 calibration=None, controller_settings=None):
    """A JSON-able dict: what ran (sim or a board), with which configuration, gains and estimator;
    controller_settings: gains set on the controller after it was made from `gains` (a replay's --set)."""
    return {
        "sbmb_version": sbmb.__version__,
        "start_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "source": source,
        "board": board,
        "controller": controller,
        "filter": estimator,
        "filter_settings": dict(estimator_settings or {}),
        "config_path": params.source,
        "config": params.as_dict(),
        "gains": gains,
        "controller_settings": dict(controller_settings or {}),
        "calibration": calibration,
    }


def meta_path(log_path):
    """Where a CSV log's settings live: run.csv -> run.meta.json."""
    root, ext = os.path.splitext(log_path)
    return (root if ext.lower() == ".csv" else log_path) + ".meta.json"


def write_meta(log_path, metadata):
    """Writes the settings file beside a CSV log atomically."""
    path = meta_path(log_path)
    write_text_atomic(path, json.dumps(metadata, indent=1, sort_keys=True) + "\n")
    return path


def read_meta(log_path):
    """The settings beside a CSV log (checked), or {} when there are none."""
    path = meta_path(log_path)
    if not os.path.exists(path):
        return {}
    try:
        with open(path, "rb") as f:
            data = json.loads(f.read().decode("utf-8"))
    except RecursionError:
        raise UserError("%s: not a readable settings file (JSON nested too deeply)" % path) from None
    except (OSError, ValueError) as exc:  # UnicodeDecodeError too
        raise UserError("%s: not a readable settings file (%s)" % (path, str(exc)[:120])) from None
    return check_metadata(data, path)


# key -> the kinds its value may be (None: may be absent or null)
_KINDS = {"sbmb_version": (str,), "start_utc": (str,), "source": (str,), "board": (str,),
          "controller": (str,),
          "filter": (str,), "filter_settings": (dict,), "config_path": (str,), "config": (dict,),
          "gains": (dict,), "controller_settings": (dict,), "calibration": (str,)}


def check_metadata(data, where):
    """data if it is a settings object whose known keys hold values of their kinds (controller_settings:
    numbers), else UserError naming where and the key."""
    if not isinstance(data, dict):
        raise UserError("%s: the settings are not a JSON object" % where)
    for key, kinds in _KINDS.items():
        value = data.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, kinds)):
            raise UserError("%s: %s = %s is not %s" % (where, key, json.dumps(value)[:60],
                                                       "an object" if kinds == (dict,) else "text"))
    for key, value in (data.get("controller_settings") or {}).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError("%s: controller_settings.%s = %s is not a number"
                            % (where, key, json.dumps(value)[:60]))
    return data

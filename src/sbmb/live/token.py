"""The live view's access token, after Jupyter's: random, printed in the page's URL, required on every
request but the page itself, and kept in a file only its owner can read so that a bookmark survives
a restart.

`load_token(new=False)` returns the token in `token_path()` ($XDG_CONFIG_HOME/sbmb/live-token, default
~/.config/sbmb/live-token), making one (TOKEN_BYTES random bytes, URL-safe base64) when the file is
absent or `new` is set. A file that others can read, or that holds anything but a token, is refused
with the way out (`--live-token new`): a token that leaked is not one. `matches(token, given)` compares
in constant time.
"""

import hmac
import os
import re
import secrets
import stat

from sbmb.atomic import write_text_atomic
from sbmb.errors import UserError

TOKEN_BYTES = 24  # 192 bits (at least 128 asked for): 32 URL-safe characters
_TOKEN = re.compile(r"^[A-Za-z0-9_-]{22,128}$")  # 22 characters hold 128 bits


def token_path():
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return os.path.join(base, "sbmb", "live-token")


def load_token(new=False, path=None):
    path = path or token_path()
    if not new and os.path.exists(path):
        return _read(path)
    token = secrets.token_urlsafe(TOKEN_BYTES)
    _write(path, token)
    return token


def matches(token, given):
    """True when `given` (str or None) is the token; the time taken does not depend on where they differ."""
    if not isinstance(given, str) or not given.isascii():
        return False
    return hmac.compare_digest(token.encode("ascii"), given.encode("ascii"))


def _read(path):
    try:
        mode = os.stat(path).st_mode
        if mode & (stat.S_IRWXG | stat.S_IRWXO):
            raise UserError("%s: the live view's token file is readable by others (mode %03o, expected 600): "
                            "make a new token with --live-token new" % (path, stat.S_IMODE(mode)))
        with open(path, "rb") as f:
            data = f.read(4096)
    except OSError as exc:
        raise UserError("%s: cannot read the live view's token (%s)" % (path, exc.strerror or exc)) from None
    text = data.decode("ascii", "replace").strip()
    if not _TOKEN.match(text):
        raise UserError("%s: not a live view token (expected 22-128 URL-safe characters): make a new one "
                        "with --live-token new" % path)
    return text


def _write(path, token):
    """The token file, written atomically with mode 0600 from its creation (never readable by others)."""
    try:
        os.makedirs(os.path.dirname(path), mode=0o700, exist_ok=True)
        write_text_atomic(path, token + "\n", mode=0o600)
    except OSError as exc:
        raise UserError("%s: cannot write the live view's token (%s)" % (path, exc.strerror or exc)) from None

"""Who may use the live view: the checks every request passes before it is served.

- Host (DNS rebinding): a page on a domain that resolves to this machine is refused: the Host header
  must be an IP address, `localhost`, or this machine's own name (`NAME`, `NAME.local`), else 403.
- Origin (cross-site requests): browsers send Origin on every cross-site POST and every WebSocket
  handshake; one that is not the server's own origin (`http://` + the Host the request came to) is
  refused with 403, the token notwithstanding. A request without Origin (curl, a script) is not a
  browser's cross-site request and goes on to the token.
- The token (sbmb.live.token): every request but the page and its static files needs it, as
  `Authorization: Bearer TOKEN` or `?token=TOKEN`; without it 401.

`refusal(request, token, names, open_paths)` returns None when the request may be served, else an
HttpError to answer. Each check names only what is wrong, never the token.
"""

import ipaddress
import socket
import urllib.parse

from sbmb.live.http_request import HttpError
from sbmb.live.token import matches


def own_names():
    """The host names this machine answers to in a URL: localhost, its name and NAME.local."""
    names = {"localhost"}
    try:
        host = socket.gethostname().lower().rstrip(".")
    except OSError:
        host = ""
    if host:
        short = host.split(".")[0]
        names |= {host, short, short + ".local", host + ".local"}
    return names


def split_host(text):
    """(host in lower case, port or None) of a Host header or an origin's authority; ValueError if neither."""
    text = text.strip().lower()
    if text.startswith("["):
        end = text.find("]")
        if end < 0:
            raise ValueError(text)
        host, rest = text[1:end], text[end + 1:]
        ipaddress.IPv6Address(host)
    else:
        host, colon, port = text.partition(":")
        rest = colon + port
    if rest and (not rest.startswith(":") or not rest[1:].isdigit() or not rest[1:].isascii()
                 or int(rest[1:]) > 65535):
        raise ValueError(text)
    if not host:
        raise ValueError(text)
    return host.rstrip(".") if not text.startswith("[") else host, int(rest[1:]) if rest else None


def host_allowed(host, names):
    """True for an IP address literal, or one of `names` (own_names())."""
    try:
        ipaddress.ip_address(host)
        return True
    except ValueError:
        return host in names


def same_origin(origin, host_header):
    """True when the Origin header is http:// + the authority the request was sent to."""
    try:
        parts = urllib.parse.urlsplit(origin)
        if parts.scheme != "http" or parts.path or parts.query or parts.fragment or parts.username:
            return False
        return _normal(split_host(parts.netloc)) == _normal(split_host(host_header))
    except ValueError:
        return False


def _normal(host_port):
    host, port = host_port
    return host, 80 if port is None else port


def given_token(request):
    """The token the request carries (Authorization: Bearer, else ?token=), or None."""
    auth = request.header("authorization")
    if auth is not None:
        scheme, _, value = auth.partition(" ")
        return value.strip() if scheme.lower() == "bearer" else None
    values = request.query.get("token")
    return values[0] if values and len(values) == 1 else None


def refusal(request, token, names, open_paths):
    """None, or the HttpError (403, 401) the request gets; `open_paths(path)`: True for the page and its
    static files, which need no token."""
    host_header = request.header("host")
    if host_header is not None:
        try:
            host, _ = split_host(host_header)
        except ValueError:
            return HttpError(400, "malformed Host header")
        if not host_allowed(host, names):
            return HttpError(403, "Host %r is not this machine: use its IP address, localhost or %s"
                             % (host[:64], " / ".join(sorted(n for n in names if n != "localhost"))
                                or "its name"))
    origin = request.header("origin")
    if origin is not None and not (host_header is not None and same_origin(origin, host_header)):
        return HttpError(403, "cross-origin request refused (Origin %r is not this server)" % origin[:80])
    if open_paths(request.path):
        return None
    if not matches(token, given_token(request)):
        return HttpError(401, "this needs the live view's token: open the URL sbmb printed "
                         "(http://HOST:PORT/?token=...)", [("WWW-Authenticate", 'Bearer realm="sbmb live"')])
    return None

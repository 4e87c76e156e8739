"""Gains that cannot balance the believed model are refused as live changes, from the page (POST
/params on a real server) and the RC link's line protocol, and from an overlay at load, each with the
line naming the gain, its value and the unstable eigenvalue; nothing of them reaches the loop. A
redesign or a gain that balances still goes through."""

import threading

import pytest

from control_oracle import dlqr_gains
from live_loop import PARAMS, shipped_k
from sbmb.errors import ConfigError
from sbmb.live import line_commands
from test_server import Live, get_json

K = shipped_k()
CASES = [  # (label, {name: value}) each of which cannot balance with the shipped gains for the rest
    ("sign-flipped k_lean", {"controller.k_lean": -K[0]}),
    ("sign-flipped k_rate", {"controller.k_rate": -K[1]}),
    ("k_lean too weak to hold the bike", {"controller.k_lean": -20.0}),
]


@pytest.fixture
def live(tmp_path):
    s = Live(tmp_path)
    yield s
    s.close()


def assert_untouched(live):
    live.loop.run(3)
    assert (live.loop.controller.k_lean, live.loop.controller.k_rate, live.loop.controller.k_wheel) == K
    assert all(p["state"] == "saved" for p in live.tuner.list())


@pytest.mark.parametrize("label, change", CASES, ids=[c[0] for c in CASES])
def test_the_page_cannot_set_gains_that_cannot_balance(live, label, change):
    (name, value), = change.items()
    code, answer = get_json(live.url + "params", "POST", {"name": name, "value": value})
    assert code == 400
    assert answer["error"].startswith("%s = %.6g cannot balance the believed model" % (name, value))
    assert "eigenvalue z = " in answer["error"] and "outside the unit circle" in answer["error"]
    assert_untouched(live)


@pytest.mark.parametrize("label, change", CASES, ids=[c[0] for c in CASES])
def test_the_line_protocol_cannot_set_gains_that_cannot_balance(live, label, change):
    (name, value), = change.items()
    replies = []
    line_commands.execute(live.tuner, "set %s %r" % (name, value), replies.append)
    assert len(replies) == 1 and replies[0].startswith("error: %s = %.6g cannot balance" % (name, value))
    assert_untouched(live)


def test_a_negated_gain_set_cannot_be_built_one_gain_at_a_time(live):
    """Each step toward -K is checked with the gains already asked for: the first that tips it over is
    refused."""
    answers = [get_json(live.url + "params", "POST", {"name": n, "value": -v})[0]
               for n, v in zip(("controller.k_wheel", "controller.k_rate", "controller.k_lean"), K[::-1])]
    assert 400 in answers and live.loop.controller.k_lean == K[0]


def test_gains_that_balance_and_a_redesign_still_go_through(live):
    code, answer = get_json(live.url + "params", "POST", {"name": "controller.k_lean", "value": 1.2 * K[0]})
    assert code == 200 and answer["state"] == "pending"
    code, answer = get_json(live.url + "params", "POST", {"name": "lqr.q_lean", "value": 2e5})
    assert code == 200
    idle = threading.Event()
    live.tuner._submit(idle.set)  # behind the redesign in the tuner's worker: it has posted its gains
    assert idle.wait(60.0)
    live.loop.run(2)
    redesigned = dlqr_gains((2e5,) + tuple(PARAMS.controller.fast_lqr_q[1:]), PARAMS.controller.lqr_r,
                            1.0 / PARAMS.loop.rate_hz)
    assert live.loop.controller.k_lean == pytest.approx(redesigned[0], rel=1e-8)  # the weight came after


@pytest.mark.parametrize("label, change", CASES, ids=[c[0] for c in CASES])
def test_an_overlay_with_gains_that_cannot_balance_is_refused_at_load(live, tmp_path, label, change):
    (name, value), = change.items()
    overlay = tmp_path / "bad.toml"
    overlay.write_text('controller_name = "lqr-fast"\n[controller]\n%s = %r\n' % (name.split(".")[1], value))
    with pytest.raises(ConfigError) as exc:
        live.tuner.load_overlay(str(overlay))
    assert str(exc.value).startswith("%s: %s = %.6g cannot balance" % (overlay, name, value))
    assert_untouched(live)
    assert live.tuner.tunables.get(name).value == live.tuner.tunables.get(name).applied


def test_an_overlay_whose_weights_redesign_stable_gains_loads(live, tmp_path):
    overlay = tmp_path / "ok.toml"
    overlay.write_text('controller_name = "lqr-fast"\n[lqr]\nq_lean = 200000.0\n')
    assert live.tuner.load_overlay(str(overlay)) == 1
    assert PARAMS is not None and live.loop.controller.k_lean != K[0]


if __name__ == "__main__":  # `python tests/live/test_unstable_gains.py`: each case's answers, page and line
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        server = Live(Path(tmp))
        try:
            negated = {"controller.k_lean": -K[0], "controller.k_rate": -K[1], "controller.k_wheel": -K[2]}
            for label, change in CASES + [("negated (the three, one at a time)", negated)]:
                for name, value in change.items():
                    code, answer = get_json(server.url + "params", "POST", {"name": name, "value": value})
                    replies = []
                    line_commands.execute(server.tuner, "set %s %r" % (name, value), replies.append)
                    print("%s: POST /params %s = %.6g -> %d %s" % (label, name, value, code,
                                                                   answer.get("error", answer.get("state"))))
                    print("%s: line 'set %s %.6g' -> %s" % (label, name, value, replies[0]))
            server.loop.run(3)
            print("loop's gains after all of them: %r (shipped %r)" % (
                (server.loop.controller.k_lean, server.loop.controller.k_rate,
                 server.loop.controller.k_wheel), K))
        finally:
            server.close()

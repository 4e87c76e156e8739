"""Arm, disarm and reset from the live page, decided by the supervisor in the loop thread.

`Arming.request("arm" | "disarm" | "reset")` hands a sbmb.core.arming.Request to the loop
(`BalanceLoop.request`) and waits for its answer: "" when it was done, else why not (the pre-arm checks
and the rules for a latched fault are the supervisor's). A request the loop has not taken within
ANSWER_TIMEOUT_S is cancelled, so it can never take effect later.
Returns (done, state after, message).
"""

import threading

from sbmb.core.arming import ACTIONS, Request

ANSWER_TIMEOUT_S = 1.0
DONE = {"arm": "armed", "disarm": "disarmed", "reset": "fault reset"}
BY = "the live view"


class Arming:
    """`submit(req)`: the loop's request entry (BalanceLoop.request); `supervisor`: read for its state."""

    def __init__(self, submit, supervisor):
        self.submit = submit
        self.supervisor = supervisor

    def request(self, action):
        if action not in ACTIONS:
            return False, self.supervisor.state, "unknown request %r" % action
        done = threading.Event()
        after = {}

        def answered(_req):  # in the loop's thread, right after the supervisor's answer
            after["state"] = self.supervisor.state
            done.set()

        req = self.submit(Request(action, BY, on_answer=answered))
        if not done.wait(ANSWER_TIMEOUT_S):
            if req.cancel():
                return False, self.supervisor.state, ("the loop did not take it within %.0f s: cancelled, it "
                                                      "will not happen" % ANSWER_TIMEOUT_S)
            if not done.wait(ANSWER_TIMEOUT_S):  # taken just now: its answer follows
                return False, self.supervisor.state, "the loop took it but gave no answer"
        return not req.answer, after["state"], req.answer or DONE[action]

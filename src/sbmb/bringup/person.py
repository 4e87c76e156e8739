"""The person at the bike, as the bring-up steps see them (the terminal's, or the simulated hand).

A person `say`s nothing back; `do(action, text)` gets the bike into a pose or does something (returns
when done); `ask(question, text, choices)` returns one of the choices' keys; `consent(text)` is asked
before anything can move and is True only when the owner meant it (--yes says so in advance). The
action and question names are the simulated hand's vocabulary (sbmb.sim.hand); the text is for people.
"""

import sys

from sbmb.errors import UserError

ACTIONS = ("upright", "tilt_right", "tilt_forward", "roll_right_and_back", "pitch_forward_and_back",
           "stand_hold", "lift_rear", "on_ground", "watch_bars", "rc_send", "stand_arm")
QUESTIONS = ("drive_turned", "steer_moved", "steer_straight", "steer_free")


class ConsolePerson:
    """The owner at a terminal: instructions on `out`, answers from `read_line` (input by default)."""

    def __init__(self, yes=False, out=None, read_line=None, interactive=None):
        self.yes = yes
        self.out = out or (lambda text: print(text, file=sys.stderr))
        self._read_line = read_line or input
        self.interactive = sys.stdin.isatty() if interactive is None else interactive

    def say(self, text):
        self.out(text)

    def _line(self, prompt):
        if not self.interactive:
            raise UserError("bring-up needs you at the bike: run sbmb bringup in a terminal (this step asks: "
                            "%s)" % prompt.strip())
        try:
            return self._read_line(prompt).strip()
        except EOFError:
            raise UserError("bring-up needs you at the bike: the terminal closed while asking: %s"
                            % prompt.strip())

    def do(self, action, text):
        self.out(text)
        self._line("Press Enter when done (Ctrl-C stops with every motor off) ")

    def ask(self, question, text, choices):
        keys = [k for k, _ in choices]
        prompt = "%s [%s] " % (text, ", ".join("%s = %s" % kv for kv in choices))
        while True:
            answer = self._line(prompt).lower()
            if answer in keys:
                return answer
            self.out("  answer one of: %s" % ", ".join(keys))

    def consent(self, text):
        self.out(text)
        if self.yes:
            self.out("  (--yes: going ahead)")
            return True
        return self._line("Type yes to go ahead, anything else skips it: ").lower() == "yes"

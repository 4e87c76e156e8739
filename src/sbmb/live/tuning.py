"""Moves tunable changes into the running loop at a period boundary, and saves them.

`Tuner.set`, `revert` and `save` may be called from any thread (the web server's handlers, the loop
itself for the RC link's line protocol). A change is checked at once (unknown name, wrong type, out of
range, gains that together cannot balance the believed model: `UserError` with the reason), marked pending,
and handed to the loop with `post(fn)` (`BalanceLoop.post`): the loop swaps it in at the start of its next
period and marks it applied. A change of an LQR weight first redesigns the gains in the tuner's worker thread
(pure-Python DARE, about a millisecond on a laptop), then posts weights and gains together; a gain typed while
a redesign runs wins over it. Every change swapped in is handed to `record(text)` (`BalanceLoop.note_change`:
the telemetry row's `param_change`, old and new value and where it came from), so that `sbmb replay`
applies it at the same period. `save` writes the overlay TOML atomically; `load_overlay` applies one
before the loop starts.
"""

import queue
import threading
import time

from sbmb.atomic import write_text_atomic
from sbmb.core.tunables import PENDING, SAVED, format_change, same
from sbmb.errors import ConfigError, UserError
from sbmb.tomlfile import read_toml


class Change:
    """A request in flight: `wait(timeout_s)` returns "" once it went to the loop, or the reason it
    was refused (a redesign that failed); None while still being worked on."""

    def __init__(self, done=True, error=""):
        self._event = threading.Event()
        self.error = error
        if done:
            self._event.set()

    def finish(self, error=""):
        self.error = error
        self._event.set()

    def wait(self, timeout_s=None):
        return self.error if self._event.wait(timeout_s) else None


class Tuner:
    """The tunables of one run. `post(fn)`: runs fn in the loop thread at a period boundary;
    `redesign(weights) -> gains` ({name: value} both), for the tunables marked `redesign`;
    `record(text)`: called in the loop thread with each change swapped in (sbmb.core.tunables.format_change);
    `overlay_path` None: the run has no overlay file (save is refused, saying how to name one)."""

    def __init__(self, tunables, post, overlay_path, redesign=None, record=None):
        self.tunables = tunables
        self.post = post
        self.record = record
        self.overlay_path = overlay_path
        self._redesign = redesign
        self._weights = [t for t in tunables if t.redesign]
        self._lock = threading.Lock()
        self._jobs = None
        self._worker = None

    # --- any thread ---
    def list(self):
        return [t.as_dict() for t in self.tunables]

    def set(self, name, value, source="page"):
        """Requests name = value; returns a Change. UserError (with the reason) when refused. `source`:
        who asked (page, line), as the log records it."""
        t = self.tunables.get(name)
        number = self.tunables.check(name, value)
        with self._lock:
            self.tunables.check_together({name: number})
            t.value = number
            t.error = ""
            t.requested += 1
            n = t.requested
            seen = {u.name: u.requested for u in self.tunables}  # a gain typed after this wins
        if not t.redesign:
            self._post_swap([(t, number, n)], source)
            return Change()
        change = Change(done=False)
        self._submit(lambda: self._redesign_now(change, seen, source))
        return change

    def revert(self, source="page"):
        """Every tunable back to its saved value (no redesign: the saved gains go with the saved weights)."""
        with self._lock:
            changes = []
            for t in self.tunables:
                if t.state() != SAVED or not same(t.value, t.saved):
                    t.value = t.saved
                    t.error = ""
                    t.requested += 1
                    changes.append((t, t.saved, t.requested))
        if changes:
            self._post_swap(changes, source + " revert")
        return len(changes)

    def save(self, settle_s=2.0):
        """Writes the applied values that differ from the configuration to the overlay; returns its path.
        Waits up to settle_s for pending changes to reach the loop first ("set, then save" saves the set)."""
        if self.overlay_path is None:
            raise UserError("not saved: this run has no overlay file (--tunables none, or the shipped "
                            "configuration); start it with --tunables PATH, or --config FILE to keep the "
                            "overlay beside that file")
        deadline = time.monotonic() + settle_s
        while any(t.state() == PENDING for t in self.tunables):
            if time.monotonic() > deadline:
                raise UserError("not saved: %s still pending after %.0f s (is the loop running?)"
                                % (", ".join(t.name for t in self.tunables if t.state() == PENDING),
                                   settle_s))
            time.sleep(0.005)
        with self._lock:
            text = self.tunables.overlay_text()
            applied = [(t, t.applied) for t in self.tunables]
        try:
            write_text_atomic(self.overlay_path, text)
        except OSError as exc:
            raise UserError("%s: cannot write the tunables overlay: %s" % (self.overlay_path, exc)) from None
        for t, value in applied:
            t.saved = value
        return self.overlay_path

    def save_async(self, done):
        """save() in the worker thread; done(path, error) is called from there (for the loop thread)."""
        def job():
            try:
                done(self.save(), "")
            except UserError as exc:
                done(None, str(exc))
        self._submit(job)

    def close(self):
        if self._worker is not None:
            self._jobs.put(None)
            self._worker.join(5.0)
            self._worker = None

    # --- before the loop starts ---
    def load_overlay(self, path):
        """Applies the overlay at path (weights redesign the gains first, then saved gains win);
        the loop must not run yet. Returns the number of values taken from it."""
        changes = self.tunables.load_overlay(read_toml(path, "tunables overlay"), path)
        for t, value in changes:
            t.value = value
        weights_changed = any(t.redesign for t, _ in changes)
        if weights_changed and self._redesign is not None:
            try:
                gains = self._checked_gains({t.name: t.value for t in self._weights})
            except (UserError, ValueError) as exc:
                raise ConfigError("%s: its LQR weights give gains the loop refuses: %s"
                                  % (path, exc)) from None
            given = set(t.name for t, _ in changes)
            for name, value in gains.items():
                if name not in given:
                    self.tunables.get(name).value = value
        try:
            self.tunables.check_together({t.name: t.value for t in self.tunables
                                          if not same(t.value, t.applied)})
        except UserError as exc:
            for t in self.tunables:
                t.value = t.applied  # nothing of the overlay is taken
            raise ConfigError("%s: %s" % (path, exc)) from None
        for t in self.tunables:
            t.apply(t.value)
            t.applied = t.saved = t.value
        return len(changes)

    # --- internals ---
    def _post_swap(self, changes, source):
        """Posts [(tunable, value, request number)]; a change superseded by a later request is skipped."""
        def swap():
            for t, value, n in changes:
                if t.requested == n:
                    if self.record is not None:
                        self.record(format_change(t.name, t.applied, value, source))
                    t.apply(value)
                    t.applied = value
                    t.applied_at_s = time.monotonic()
                    t.applied_request = n
        self.post(swap)

    def _redesign_now(self, change, seen, source):
        """Worker thread: gains from the weights as they are now, posted with them; a gain requested
        after the weight (its request number beyond `seen`) is left as typed."""
        with self._lock:
            weights = [(t, t.value, t.requested) for t in self._weights]
        try:
            gains = self._checked_gains({t.name: value for t, value, _ in weights})
            with self._lock:  # with the gains typed since, which stay as typed
                self.tunables.check_together({name: value for name, value in gains.items()
                                              if self.tunables.get(name).requested == seen[name]})
        except (UserError, ValueError) as exc:
            error = "redesign refused: %s" % exc
            with self._lock:
                for t, _, n in weights:
                    if t.requested == n:
                        t.value = t.applied
                        t.applied_request = n
                        t.error = error
            change.finish(error)
            return
        with self._lock:
            swaps = list(weights)
            for name, value in gains.items():
                g = self.tunables.get(name)
                if g.requested == seen[name]:
                    g.value = value
                    g.requested += 1
                    swaps.append((g, value, g.requested))
        self._post_swap(swaps, source)
        change.finish("")

    def _checked_gains(self, weights):
        gains = self._redesign(weights)
        for name, value in gains.items():
            self.tunables.check(name, value)
        self.tunables.check_together(gains)
        return gains

    def _submit(self, job):
        with self._lock:
            if self._worker is None:
                self._jobs = queue.Queue()
                self._worker = threading.Thread(target=self._work, name="sbmb-tuner", daemon=True)
                self._worker.start()
        self._jobs.put(job)

    def _work(self):
        while True:
            job = self._jobs.get()
            if job is None:
                return
            job()

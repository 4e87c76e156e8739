// Drive and steer from the page: the keyboard (arrow keys and WASD), a gamepad (the browser's Gamepad
// API) and a touch pad, sent as the RC app's characters (POST /rc) into the board's RC parser, as the
// Bluetooth app's would be. Every RESEND_S while the page has the controls it sends what is held: F / B
// (drive), G / I / H / J (drive and steer left / right), L / R (steer), S (nothing held: stop). A
// steering control held steps the bars one character a resend up to the full turn (/info
// drive.steer_steps); let go, they step back to straight. Dead man: releasing everything sends S; the
// page losing focus, being hidden or losing its WebSocket sends S once and then nothing, so the RC
// link's own timeout stops the drive and straightens the bars (the supervisor's rc_link_lost). While
// disarmed the characters go out but move nothing (the loop ignores the rider then).
"use strict";
(function () {
  const KEYS = {
    ArrowUp: "up", KeyW: "up", ArrowDown: "down", KeyS: "down",
    ArrowLeft: "left", KeyA: "left", ArrowRight: "right", KeyD: "right",
  };
  const SPEED_KEYS = {Digit1: "1", Digit2: "2", Digit3: "3", Digit4: "4", Digit5: "5",
                      Digit6: "6", Digit7: "7", Digit8: "8", Digit9: "9", Digit0: "q"};
  const AXIS_DEAD = 0.25;  // a gamepad stick's rest noise
  const DRIVE_CHARS = {"1": {"-1": "G", "0": "F", "1": "I"}, "0": {"-1": "L", "0": "", "1": "R"},
                       "-1": {"-1": "H", "0": "B", "1": "J"}};

  class Drive {
    constructor(api, el) {
      this.api = api;
      this.el = el;  // {pad, status, release}
      this.held = new Set();  // keyboard controls held: up, down, left, right
      this.touch = null;  // {drive: -1|0|1, steer: -1..1} while a finger is on the pad
      this.gamepad = null;  // the same from the first gamepad's left stick / d-pad
      this.speedChar = "";  // a speed key pressed since the last send (0-9, q)
      this.engaged = false;  // the page has the controls: sending every resend
      this.count = 0;  // steering characters sent, net (+ right): where the page put the bars
      this.inFlight = false;
      this.sent = [];  // every character string sent, in order (the browser tests read it)
      this.answer = null;  // the last answer of POST /rc
      this.error = "";
      this.resendS = 0.05;
      this.steerSteps = 10;
      this.linkTimeoutS = 0.5;
      this.lastSendMs = 0;
      this.timer = null;
      this.state = "";  // the supervisor's state from the telemetry
      this.enabled = false;  // /info offers driving (a replay does not)
    }

    configure(info) {
      if (!info) return;
      this.enabled = true;
      this.resendS = info.resend_s || this.resendS;
      this.steerSteps = info.steer_steps || this.steerSteps;
    }

    // --- what is held ---
    wanted() {
      let drive = 0, steer = 0;
      if (this.held.has("up")) drive += 1;
      if (this.held.has("down")) drive -= 1;
      if (this.held.has("left")) steer -= 1;
      if (this.held.has("right")) steer += 1;
      for (const other of [this.touch, this.gamepad]) {
        if (!other) continue;
        if (!drive) drive = other.drive;
        if (!steer) steer = other.steer;
      }
      return {drive, steer: Math.max(-1, Math.min(1, steer))};
    }
    anyHeld() {
      const w = this.wanted();
      return w.drive !== 0 || w.steer !== 0;
    }

    // The characters of one resend: drive and one steering step toward the target, "S" first when not
    // driving (a steering character alone leaves the drive as it was).
    nextChars() {
      const {drive, steer} = this.wanted();
      const target = Math.round(steer * this.steerSteps);
      const step = Math.sign(target - this.count);
      let chars = DRIVE_CHARS[String(drive)][String(step)];
      if (drive === 0) chars = "S" + chars;
      this.count += step;
      if (this.speedChar) { chars = this.speedChar + chars; this.speedChar = ""; }
      return chars;
    }

    // --- sending ---
    engage() {
      if (this.engaged || !this.enabled) return;
      // the link centred the bars
      if (Date.now() - this.lastSendMs > 1000 * this.linkTimeoutS) this.count = 0;
      this.engaged = true;
      this.tick();
      this.timer = setInterval(() => this.tick(), 1000 * this.resendS);
      this.show();
    }
    // Dead man: S once, then silence (the link's timeout does the rest).
    disengage(why) {
      this.held.clear();
      this.touch = null;
      if (!this.engaged) return;
      this.engaged = false;
      clearInterval(this.timer);
      this.timer = null;
      this.send("S", true);
      this.error = why || "";
      this.show();
    }
    tick() {
      this.pollGamepad();
      if (!this.engaged || this.inFlight) return;  // one request at a time: the next resend sends the latest
      this.send(this.nextChars());
    }
    async send(chars, last) {
      this.inFlight = !last;
      this.sent.push(chars);
      this.lastSendMs = Date.now();
      const {ok, answer} = await this.api.post("/rc", {chars});
      this.inFlight = false;
      if (ok) { this.answer = answer; this.error = ""; } else { this.error = answer.error || "refused"; }
      this.show();
    }

    // --- inputs ---
    keyDown(event) {
      if (isTyping(event.target)) return false;
      const control = KEYS[event.code];
      if (control) {
        this.held.add(control);
        this.engage();
        return true;
      }
      if (SPEED_KEYS[event.code]) { this.speedChar = SPEED_KEYS[event.code]; this.engage(); return true; }
      if (event.code === "Escape") { this.disengage("let go (Esc)"); return true; }
      return false;
    }
    keyUp(event) {
      const control = KEYS[event.code];
      if (!control) return false;
      this.held.delete(control);
      return true;
    }
    pollGamepad() {
      const pads = navigator.getGamepads ? navigator.getGamepads() : [];
      const pad = Array.from(pads || []).find((p) => p && p.connected);
      if (!pad) { this.gamepad = null; return; }
      const x = pad.axes[0] || 0, y = pad.axes[1] || 0;
      const button = (i) => pad.buttons[i] && pad.buttons[i].pressed;
      let drive = y < -AXIS_DEAD ? 1 : y > AXIS_DEAD ? -1 : 0;
      let steer = Math.abs(x) > AXIS_DEAD ? x : 0;
      if (button(12)) drive = 1;  // the standard mapping's d-pad
      if (button(13)) drive = -1;
      if (button(14)) steer = -1;
      if (button(15)) steer = 1;
      this.gamepad = drive || steer ? {drive, steer} : null;
      if (this.gamepad) this.engage();
    }
    touchAt(clientX, clientY) {
      const r = this.el.pad.getBoundingClientRect();
      const x = 2 * (clientX - r.left) / r.width - 1, y = 2 * (clientY - r.top) / r.height - 1;
      this.touch = {drive: y < -0.2 ? 1 : y > 0.2 ? -1 : 0,
                    steer: Math.abs(x) > 0.15 ? Math.max(-1, Math.min(1, x)) : 0};
      this.engage();
      this.show();
    }
    touchEnd() { this.touch = null; this.show(); }

    show() {
      const w = this.wanted();
      const a = this.answer;
      const parts = [this.engaged ? "driving from this page" :
                     "not sending (arrow keys / WASD, a gamepad or the pad)"];
      if (a && typeof a.drive === "number") {
        parts.push("RC: drive " + Math.round(100 * a.drive) + " %, bars " +
                   (a.steer_deg - a.centre_deg).toFixed(0) + "° of servo" +
                   (a.link_up ? "" : " (link down)"));
      }
      const held = (w.drive > 0 ? "↑" : w.drive < 0 ? "↓" : "") +
                   (w.steer < 0 ? "←" : w.steer > 0 ? "→" : "");
      if (this.engaged) parts.push("held: " + (held || "nothing"));
      if (this.engaged && this.state && this.state !== "armed") {
        parts.push(this.state + ": the drive keys move nothing");
      }
      if (this.error) parts.push(this.error);
      this.el.status.textContent = parts.join(" · ");
      this.el.status.classList.toggle("error", !!this.error && this.error.indexOf("let go") !== 0);
      this.el.pad.classList.toggle("active", !!this.touch);
    }
  }

  function isTyping(target) {
    return target &&
      (target.tagName === "INPUT" || target.tagName === "SELECT" || target.tagName === "TEXTAREA");
  }

  function install(api, el) {
    const drive = new Drive(api, el);
    window.addEventListener("keydown", (e) => { if (drive.keyDown(e)) e.preventDefault(); });
    window.addEventListener("keyup", (e) => { if (drive.keyUp(e)) e.preventDefault(); });
    window.addEventListener("blur", () => drive.disengage("the page lost focus: stopped"));
    document.addEventListener("visibilitychange", () => {
      if (document.hidden) drive.disengage("the page was hidden: stopped");
    });
    el.release.addEventListener("click", () => drive.disengage("let go"));
    const pad = el.pad;
    const touched = (e) => {
      e.preventDefault();
      const t = e.touches[0];
      if (t) drive.touchAt(t.clientX, t.clientY);
    };
    pad.addEventListener("touchstart", touched, {passive: false});
    pad.addEventListener("touchmove", touched, {passive: false});
    pad.addEventListener("touchend", (e) => { e.preventDefault(); if (!e.touches.length) drive.touchEnd(); });
    pad.addEventListener("touchcancel", () => drive.touchEnd());
    pad.addEventListener("pointerdown", (e) => {
      if (e.pointerType === "mouse") {
        pad.setPointerCapture(e.pointerId);
        drive.touchAt(e.clientX, e.clientY);
      }
    });
    pad.addEventListener("pointermove", (e) => {
      if (e.pointerType === "mouse" && drive.touch) drive.touchAt(e.clientX, e.clientY);
    });
    pad.addEventListener("pointerup", (e) => { if (e.pointerType === "mouse") drive.touchEnd(); });
    let gamepads = null;  // polled while not engaged (engaged, every resend polls)
    window.addEventListener("gamepadconnected", () => {
      if (!gamepads) gamepads = setInterval(() => { if (!drive.engaged) drive.pollGamepad(); }, 50);
    });
    drive.show();
    return drive;
  }

  window.SbmbDrive = {Drive, install};
})();

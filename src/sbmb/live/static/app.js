// The live page: telemetry from /ws into the strip charts and the 3-D view, the supervisor's state,
// the parameter panel (GET/POST /params, save, revert) and arm/disarm, every request through
// SbmbApi (api.js). Plain JS, no build step.
"use strict";
(function () {
  const {Telemetry, TimeView, StripChart, formatValue} = window.SbmbCharts;
  const $ = (id) => document.getElementById(id);
  const data = new Telemetry(8000);
  const view = new TimeView(Number($("window").value));
  // What the page knows, readable from outside (the browser tests look at it).
  const live = window.sbmbLive = {info: null, latest: null, connected: false, params: [], draws: 0, view};
  // New rows redraw at most MAX_FPS times a second (painting is most of what the page costs a
  // browser); a pan, zoom or hover redraws at the next frame.
  const MAX_FPS = 15;
  let dirty = true, urgent = true, lastDraw = 0;
  view.listeners.push(() => { dirty = true; urgent = true; });

  const limits = () => (live.info && live.info.limits) || {};
  const timingStep = {key: "step_us", label: "step", color: "#7f8c8d"};
  const both = (value, axis, color) => (value ? [{value, axis, color}, {value: -value, axis, color}] : []);
  const charts = [
    new StripChart($("chart-lean"), data, view, {
      title: "lean", left: {unit: "deg"}, right: {unit: "deg/s"},
      series: [
        {key: "lean_deg", label: "estimate", color: "#c0392b"},
        {key: "acc_lean_deg", label: "accelerometer only", color: "#9aa5b1"},
        {key: "target_deg", label: "target", color: "#1d232b", dash: [5, 3]},
        {key: "true_lean_deg", label: "true (sim)", color: "#27ae60", dash: [2, 2]},
        {key: "lean_rate_deg_s", label: "rate", color: "#2980b9", axis: "right"},
      ],
    }),
    new StripChart($("chart-motor"), data, view, {
      title: "wheel motor", left: {unit: "PWM"}, right: {unit: "V"},
      series: [
        {key: "pwm", label: "PWM", color: "#8e44ad"},
        {key: "voltage_v", label: "voltage", color: "#d35400", axis: "right", dash: [4, 2]},
      ],
      lines: () => both(limits().pwm_max, "left", "#e74c3c"),
      marks: [{key: "pwm", test: (v) => limits().pwm_max && Math.abs(v) >= limits().pwm_max,
               color: "#e74c3c", label: "saturated"}],
    }),
    new StripChart($("chart-wheel"), data, view, {
      title: "reaction wheel", left: {unit: "rad/s"}, right: null,
      series: [
        {key: "wheel_speed_rad_s", label: "used by the controller", color: "#16a085"},
        {key: "wheel_speed_enc_rad_s", label: "encoder", color: "#2c3e50", dash: [5, 3]},
        {key: "true_wheel_speed_rad_s", label: "true (sim)", color: "#27ae60", dash: [2, 2]},
      ],
      lines: () => both(limits().wheel_speed_max_rad_s, "left", "#e74c3c"),
    }),
    new StripChart($("chart-ride"), data, view, {
      title: "steer and speed", left: {unit: "deg"}, right: {unit: "m/s"},
      series: [
        {key: "steer_deg", label: "steer", color: "#2980b9"},
        {key: "speed_m_s", label: "speed", color: "#c0392b", axis: "right"},
      ],
    }),
    new StripChart($("chart-timing"), data, view, {
      title: "loop timing", left: {unit: "us"}, right: null,
      series: [
        {key: "lateness_us", label: "lateness", color: "#c0392b"},
        timingStep,
      ],
    }),
  ];
  live.charts = charts;

  // --- any field of the row on a chart of its own (the field picker) ---
  const PALETTE = ["#c0392b", "#2980b9", "#27ae60", "#8e44ad", "#d35400", "#16a085", "#2c3e50"];
  const fieldInfo = (key) => ((live.info && live.info.fields) || []).find((f) => f.name === key) || null;
  let pickerKeys = "", pickerAt = -Infinity;
  // The picker lists every field the rows carry whose values are numbers (text fields have no chart).
  function refreshPicker() {
    const keys = Object.keys(data.columns)
      .filter((k) => k !== "t_s" && data.columns[k].some((v) => typeof v === "number"));
    const sorted = keys.slice().sort();
    if (sorted.join(",") === pickerKeys) return;
    pickerKeys = sorted.join(",");
    const picker = $("field-picker"), chosen = picker.value;
    picker.textContent = "";
    for (const key of sorted) {
      const option = document.createElement("option");
      const f = fieldInfo(key);
      option.value = key;
      option.textContent = key + (f && f.unit ? " [" + f.unit + "]" : "");
      picker.appendChild(option);
    }
    if (sorted.includes(chosen)) picker.value = chosen;
    showFieldHelp();
    live.fields = sorted;
  }
  function showFieldHelp() {
    const f = fieldInfo($("field-picker").value);
    $("field-help").textContent = f ? f.name + ": " + f.meaning + (f.unit ? " [" + f.unit + "]" : "") : "";
  }
  $("field-picker").addEventListener("change", showFieldHelp);
  function addChart(key) {
    const f = fieldInfo(key);
    const box = document.createElement("div");
    box.className = "custom-chart";
    box.dataset.key = key;
    const canvas = document.createElement("canvas");
    canvas.className = "chart";
    const remove = document.createElement("button");
    remove.type = "button";
    remove.textContent = "✕";
    remove.title = "remove this chart";
    box.append(canvas, remove);
    $("custom-charts").appendChild(box);
    const chart = new StripChart(canvas, data, view, {
      title: key, left: {unit: f && f.unit ? f.unit : ""}, right: null,
      series: [{key, label: f ? f.meaning.split(/[:;(]/)[0].trim() : key,
                color: PALETTE[charts.length % PALETTE.length]}],
    });
    charts.push(chart);
    remove.addEventListener("click", () => {
      charts.splice(charts.indexOf(chart), 1);
      box.remove();
      dirty = urgent = true;
    });
    dirty = urgent = true;
    return chart;
  }
  live.addChart = addChart;
  $("add-chart").addEventListener("click", () => {
    if ($("field-picker").value) addChart($("field-picker").value);
  });

  const attitude = new window.SbmbAttitude.AttitudeView($("attitude"));
  const path = new window.SbmbPath.PathView($("path"));
  const drive = live.drive = window.SbmbDrive.install(window.SbmbApi,
    {pad: $("pad"), status: $("drive-status"), release: $("drive-release")});
  $("follow-yaw").addEventListener("change", (e) => {
    attitude.followYaw = e.target.checked;
    dirty = urgent = true;
  });

  // --- controls ---
  $("pause").addEventListener("click", () => {
    view.paused = !view.paused;
    view.end = view.paused ? data.last : null;
    $("pause").textContent = view.paused ? "Resume" : "Pause";
    view.changed();
  });
  $("window").addEventListener("change", (e) => { view.span = Number(e.target.value); view.changed(); });

  function message(id, text, isError) {
    const el = $(id);
    el.textContent = text;
    el.classList.toggle("error", !!isError);
  }

  const post = window.SbmbApi.post;

  for (const action of ["arm", "disarm", "reset"]) {
    $(action).addEventListener("click", async () => {
      const {ok, answer} = await post("/" + action);
      message("arm-message", answer.message || answer.error || "", !ok);
    });
  }

  // --- telemetry ---
  function connect() {
    const ws = new WebSocket(window.SbmbApi.websocketUrl("/ws"));
    ws.onopen = () => { live.connected = true; showLink(); };
    ws.onmessage = (event) => {
      const row = JSON.parse(event.data);
      data.push(row);
      live.latest = row;
      dirty = true;
    };
    ws.onclose = () => {
      live.connected = false;
      showLink();
      drive.disengage("the connection to the bike was lost: stopped");
      setTimeout(connect, 1000);
    };
  }
  function showLink() {
    $("link").textContent = live.connected ? "streaming" : "disconnected";
    $("link").className = "tag " + (live.connected ? "on" : "off");
  }

  function showStatus(row) {
    const state = $("state");
    state.textContent = row.state || "?";
    state.className = "state " + (row.state || "");
    drive.state = row.state || "";
    $("fault").textContent = row.fault || "";
    $("clock").textContent = "t = " + row.t_s.toFixed(2) + " s";
    const deg = 180 / Math.PI;
    let q = typeof row.qw === "number" ? [row.qw, row.qx, row.qy, row.qz] : null;
    if (!q && typeof row.lean_deg === "number") {  // no attitude in the rows: the lean as a roll
      const half = row.lean_deg / deg / 2;
      q = [Math.cos(half), Math.sin(half), 0, 0];
    }
    const angles = attitude.draw(q, typeof row.steer_deg === "number" ? row.steer_deg / deg : 0);
    const leanOnly = typeof row.qw === "number" ? "" : " (lean only: no quaternion in the rows)";
    $("angles").textContent = q ? "roll " + (angles.roll * deg).toFixed(1) + "°  pitch " +
      (angles.pitch * deg).toFixed(1) + "°  yaw " + (angles.yaw * deg).toFixed(1) + "°" + leanOnly :
      "no attitude in the telemetry";
  }

  function frame(now) {
    if (dirty && (urgent || now - lastDraw >= 1000 / MAX_FPS)) {
      dirty = urgent = false;
      lastDraw = now;
      if (now - pickerAt >= 1000) { pickerAt = now; refreshPicker(); }
      for (const chart of charts) chart.draw();
      live.path = path.draw(data);
      const row = view.paused && view.end !== null ? rowAt(view.end) : live.latest;
      if (row) showStatus(row);
      live.draws += 1;
    }
    requestAnimationFrame(frame);
  }
  function rowAt(time) {
    const i = Math.min(data.index(time), data.t.length - 1);
    const row = {};
    for (const key in data.columns) row[key] = data.columns[key][i];
    return row;
  }
  window.addEventListener("resize", () => { dirty = urgent = true; });

  // --- parameters ---
  const editing = new Set();  // names whose input the user is typing in: not overwritten by refreshes

  function renderParams(list) {
    live.params = list;
    const body = $("params").querySelector("tbody");
    for (const p of list) {
      let tr = body.querySelector('tr[data-name="' + p.name + '"]');
      if (!tr) {
        tr = document.createElement("tr");
        tr.dataset.name = p.name;
        tr.title = p.help + " (range " + p.min + " … " + p.max + " " + p.unit + ")";
        tr.className = "param";
        tr.innerHTML = "<td class='pcell'><span class='pname'></span><span class='unit'></span></td>" +
          "<td><input type='text' inputmode='decimal'></td><td></td>" +
          "<td class='num'></td><td class='num'></td>";
        tr.querySelector(".pname").textContent = p.name;
        tr.querySelector(".unit").textContent = p.unit;
        const input = tr.querySelector("input");
        input.addEventListener("focus", () => editing.add(p.name));
        input.addEventListener("blur", () => { editing.delete(p.name); refreshParams(); });
        input.addEventListener("keydown", (e) => { if (e.key === "Enter") setParam(p.name, input); });
        body.appendChild(tr);
        const help = document.createElement("tr");  // what it does, in view (not only the row's tooltip)
        help.className = "param-help";
        help.dataset.help = p.name;
        help.innerHTML = "<td colspan='5'></td>";
        help.firstChild.textContent =
          (p.help || "") + " (" + p.min + " … " + p.max + (p.unit ? " " + p.unit : "") + ")";
        body.appendChild(help);
      }
      const input = tr.querySelector("input");
      if (!editing.has(p.name)) input.value = formatParam(p.value);
      tr.children[2].innerHTML = "<span class='badge " + p.state + "'>" + p.state + "</span>";
      tr.children[3].textContent = formatParam(p.applied_value);
      tr.children[4].textContent = formatParam(p.saved_value);
      tr.classList.toggle("error", !!p.error);
      if (p.error) tr.title = p.error;
    }
  }
  const formatParam = (v) => (typeof v === "number" ? String(Number(v.toPrecision(7))) : formatValue(v));

  async function refreshParams() {
    const {ok, answer} = await window.SbmbApi.get("/params");
    if (ok) renderParams(answer);  // else the server is gone or refused: the link badge and message say so
  }

  async function setParam(name, input) {
    const text = input.value.trim();
    const value = Number(text);
    if (text === "" || !isFinite(value)) {
      input.classList.add("invalid");
      message("params-message", name + ": " + JSON.stringify(text) + " is not a number", true);
      return;
    }
    const {ok, answer} = await post("/params", {name, value});
    input.classList.toggle("invalid", !ok);
    message("params-message", ok ?
      name + " = " + formatParam(answer.value) + " " + answer.unit + " (" + answer.state + ")" :
      answer.error, !ok);
    editing.delete(name);
    input.blur();
    refreshParams();
  }

  $("save").addEventListener("click", async () => {
    const {ok, answer} = await post("/params/save");
    message("params-message", ok ? "saved to " + answer.path : answer.error, !ok);
    refreshParams();
  });
  $("revert").addEventListener("click", async () => {
    const {ok, answer} = await post("/params/revert");
    message("params-message",
      ok ? answer.reverted + " parameter(s) back to their saved values" : answer.error, !ok);
    refreshParams();
  });

  // --- start ---
  if (!window.SbmbApi.hasToken) {
    message("arm-message",
      "this page needs the token: open the address sbmb printed (http://HOST:PORT/?token=...)", true);
  }
  window.SbmbApi.get("/info").then(({ok, answer}) => {
    if (!ok) { message("arm-message", answer.error || "the server refused /info", true); return; }
    const info = answer;
    live.info = info;
    if (info.drive) drive.configure(info.drive); else $("drive-box").hidden = true;
    if (info.source === "replay") {  // a recording: nothing to arm, tune or save
      $("supervisor-box").hidden = true;
      for (const id of ["save", "revert"]) $(id).hidden = true;
    }
    if (info.board === "sim") timingStep.label = "step (modelled: the sim's [timing], not measured)";
    $("source").textContent = info.source + (info.board ? " · " + info.board : "") +
      (info.controller ? " · " + info.controller : "");
    dirty = true;
  });
  refreshParams();
  setInterval(refreshParams, 500);
  connect();
  requestAnimationFrame(frame);
})();

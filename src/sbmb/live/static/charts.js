// Strip charts on a 2-D canvas: a shared time view (window length, pause, zoom, pan) over a buffer of
// telemetry rows, each chart with a left and an optional right axis, limit lines and event marks.
// Plain JS, no dependencies. Times are the loop's own t_s.
"use strict";

// Rows as columns: t[i] and one array per field, the oldest dropped past `capacity`.
class Telemetry {
  constructor(capacity) {
    this.capacity = capacity;
    this.t = [];
    this.columns = {};
    this.count = 0;  // rows received in total
  }
  push(row) {
    if (typeof row.t_s !== "number") return;
    const n = this.t.length;
    if (n && row.t_s < this.t[n - 1]) this.clear();  // a new run or a replay started again
    this.t.push(row.t_s);
    for (const key in row) {
      let col = this.columns[key];
      if (!col) col = this.columns[key] = new Array(this.t.length - 1).fill(null);
      col.push(row[key]);
    }
    for (const key in this.columns) {
      const col = this.columns[key];
      if (col.length < this.t.length) col.push(null);
    }
    this.count += 1;
    if (this.t.length > this.capacity) {
      const drop = Math.floor(this.capacity / 8);
      this.t.splice(0, drop);
      for (const key in this.columns) this.columns[key].splice(0, drop);
    }
  }
  clear() {
    this.t = [];
    this.columns = {};
  }
  get last() { return this.t.length ? this.t[this.t.length - 1] : null; }
  // first index with t >= time
  index(time) {
    let lo = 0, hi = this.t.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (this.t[mid] < time) lo = mid + 1; else hi = mid;
    }
    return lo;
  }
  valueAt(key, time) {
    const col = this.columns[key];
    if (!col || !this.t.length) return null;
    const i = Math.min(this.index(time), this.t.length - 1);
    return col[i];
  }
}

// What every chart shows: [end - span, end]; end null follows the newest row.
class TimeView {
  constructor(span) {
    this.span = span;
    this.end = null;
    this.paused = false;
    this.hover = null;  // time under the mouse, or null
    this.listeners = [];
  }
  range(data) {
    const end = this.end !== null ? this.end : (data.last !== null ? data.last : 0);
    return [end - this.span, end];
  }
  changed() { for (const f of this.listeners) f(); }
}

const CHART_FONT = "11px system-ui, sans-serif";

function niceStep(range, count) {
  const raw = range / Math.max(1, count);
  const power = Math.pow(10, Math.floor(Math.log10(raw)));
  const f = raw / power;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * power;
}

// A tick label with as many decimals as the tick step needs
function formatTick(v, step) {
  const decimals = Math.max(0, Math.min(6, -Math.floor(Math.log10(step) + 1e-9)));
  if (Math.abs(v) >= 1e5) return v.toExponential(1);
  return (Math.abs(v) < step * 1e-6 ? 0 : v).toFixed(decimals);
}

function formatValue(v) {
  if (v === null || v === undefined) return "—";
  if (typeof v !== "number") return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 0.01 || a >= 1e5)) return v.toExponential(2);
  return v.toFixed(a < 1 ? 3 : a < 100 ? 2 : 0);
}

class StripChart {
  // spec: {title, left: {unit}, right: {unit} | null, series: [{key, label, color, axis, dash}],
  //        lines: () => [{value, axis, color, label}], marks: [{key, test(v), color, label}]}
  constructor(canvas, data, view, spec) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.data = data;
    this.view = view;
    this.spec = spec;
    this.drag = null;
    this.draws = 0;
    canvas.addEventListener("wheel", (e) => this.onWheel(e), {passive: false});
    canvas.addEventListener("mousedown", (e) => {
      this.drag = {x: e.clientX, end: this.view.range(this.data)[1]};
    });
    window.addEventListener("mouseup", () => { this.drag = null; });
    canvas.addEventListener("mousemove", (e) => this.onMove(e));
    canvas.addEventListener("mouseleave", () => { this.view.hover = null; this.view.changed(); });
    canvas.addEventListener("dblclick", () => {
      this.view.span = Number(document.getElementById("window").value);
      if (!this.view.paused) this.view.end = null;
      this.view.changed();
    });
  }
  plotBox() {
    const w = this.canvas.width, h = this.canvas.height, r = window.devicePixelRatio || 1;
    // the same on every chart: times line up
    return {x0: 52 * r, x1: w - 52 * r, y0: 20 * r, y1: h - 18 * r, r};
  }
  timeAt(clientX) {
    const rect = this.canvas.getBoundingClientRect();
    const b = this.plotBox(), [t0, t1] = this.view.range(this.data);
    const x = (clientX - rect.left) * b.r;
    return t0 + (x - b.x0) / (b.x1 - b.x0) * (t1 - t0);
  }
  onWheel(e) {
    e.preventDefault();
    const factor = e.deltaY > 0 ? 1.25 : 0.8;
    this.view.span = Math.min(600, Math.max(0.5, this.view.span * factor));
    this.view.changed();
  }
  onMove(e) {
    if (this.drag && this.view.paused) {
      const rect = this.canvas.getBoundingClientRect();
      const dt = (e.clientX - this.drag.x) / rect.width * this.view.span;
      this.view.end = this.drag.end - dt;
    }
    this.view.hover = this.timeAt(e.clientX);
    this.view.changed();
  }
  resize() {
    const r = window.devicePixelRatio || 1;
    const w = Math.round(this.canvas.clientWidth * r), h = Math.round(this.canvas.clientHeight * r);
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
  }
  axisRange(axis, i0, i1, lines) {
    let lo = Infinity, hi = -Infinity;
    for (const s of this.spec.series) {
      if ((s.axis || "left") !== axis) continue;
      const col = this.data.columns[s.key];
      if (!col) continue;
      for (let i = i0; i < i1; i++) {
        const v = col[i];
        if (typeof v === "number") { if (v < lo) lo = v; if (v > hi) hi = v; }
      }
    }
    for (const l of lines) {
      if ((l.axis || "left") === axis) { lo = Math.min(lo, l.value); hi = Math.max(hi, l.value); }
    }
    if (!isFinite(lo)) { lo = -1; hi = 1; }
    if (hi - lo < 1e-9) { lo -= 1; hi += 1; }
    const pad = 0.08 * (hi - lo);
    return [lo - pad, hi + pad];
  }
  draw() {
    this.resize();
    const ctx = this.ctx, b = this.plotBox(), data = this.data, spec = this.spec;
    const [t0, t1] = this.view.range(data);
    const i0 = Math.max(0, data.index(t0) - 1), i1 = Math.min(data.t.length, data.index(t1) + 1);
    const lines = spec.lines ? spec.lines() : [];
    const axes = {left: this.axisRange("left", i0, i1, lines)};
    if (spec.right) axes.right = this.axisRange("right", i0, i1, lines);
    const X = (t) => b.x0 + (t - t0) / (t1 - t0) * (b.x1 - b.x0);
    const Y = (v, axis) => {
      const [lo, hi] = axes[axis || "left"];
      return b.y1 - (v - lo) / (hi - lo) * (b.y1 - b.y0);
    };
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.font = CHART_FONT.replace("11px", Math.round(11 * b.r) + "px");
    ctx.lineWidth = 1;
    // grid and ticks
    ctx.strokeStyle = "#e6e9ed";
    ctx.fillStyle = "#6b7682";
    ctx.textBaseline = "middle";
    for (const axis of Object.keys(axes)) {
      const [lo, hi] = axes[axis], step = niceStep(hi - lo, 4);
      ctx.textAlign = axis === "left" ? "right" : "left";
      for (let v = Math.ceil(lo / step) * step; v <= hi; v += step) {
        const y = Y(v, axis);
        if (axis === "left") { ctx.beginPath(); ctx.moveTo(b.x0, y); ctx.lineTo(b.x1, y); ctx.stroke(); }
        ctx.fillText(formatTick(v, step), axis === "left" ? b.x0 - 4 * b.r : b.x1 + 4 * b.r, y);
      }
    }
    const tStep = niceStep(t1 - t0, 8);
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (let t = Math.ceil(t0 / tStep) * tStep; t <= t1; t += tStep) {
      const x = X(t);
      ctx.beginPath(); ctx.moveTo(x, b.y0); ctx.lineTo(x, b.y1); ctx.stroke();
      ctx.fillText(formatTick(t, tStep) + " s", x, b.y1 + 3 * b.r);
    }
    ctx.strokeStyle = "#9aa5b1";
    ctx.strokeRect(b.x0, b.y0, b.x1 - b.x0, b.y1 - b.y0);
    ctx.save();
    ctx.beginPath();
    ctx.rect(b.x0, b.y0, b.x1 - b.x0, b.y1 - b.y0);
    ctx.clip();
    // limit lines
    for (const l of lines) {
      ctx.strokeStyle = l.color || "#a32020";
      ctx.setLineDash([6 * b.r, 4 * b.r]);
      const y = Y(l.value, l.axis);
      ctx.beginPath(); ctx.moveTo(b.x0, y); ctx.lineTo(b.x1, y); ctx.stroke();
    }
    ctx.setLineDash([]);
    // event marks (saturation): a band along the bottom where the test holds
    for (const m of spec.marks || []) {
      const col = data.columns[m.key];
      if (!col) continue;
      ctx.fillStyle = m.color;
      for (let i = i0; i < i1 - 1; i++) {
        if (typeof col[i] === "number" && m.test(col[i])) {
          const xa = X(data.t[i]), xb = X(data.t[i + 1]);
          ctx.fillRect(xa, b.y1 - 5 * b.r, Math.max(b.r, xb - xa), 5 * b.r);
        }
      }
    }
    // series
    ctx.lineWidth = 1.5 * b.r;
    for (const s of spec.series) {
      const col = data.columns[s.key];
      if (!col) continue;
      ctx.strokeStyle = s.color;
      ctx.setLineDash(s.dash ? s.dash.map((d) => d * b.r) : []);
      ctx.beginPath();
      let pen = false;
      for (let i = i0; i < i1; i++) {
        const v = col[i];
        if (typeof v !== "number") { pen = false; continue; }
        const x = X(data.t[i]), y = Y(v, s.axis);
        if (pen) ctx.lineTo(x, y); else ctx.moveTo(x, y);
        pen = true;
      }
      ctx.stroke();
    }
    ctx.setLineDash([]);
    const hover = this.view.hover;
    if (hover !== null && hover >= t0 && hover <= t1) {
      ctx.strokeStyle = "#1d232b";
      ctx.lineWidth = b.r;
      ctx.beginPath(); ctx.moveTo(X(hover), b.y0); ctx.lineTo(X(hover), b.y1); ctx.stroke();
    }
    ctx.restore();
    this.drawLegend(b, hover !== null && hover >= t0 && hover <= t1 ? hover : t1);
    this.draws += 1;
  }
  drawLegend(b, time) {
    const ctx = this.ctx, spec = this.spec;
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    let x = b.x0;
    ctx.fillStyle = "#1d232b";
    ctx.font = "bold " + Math.round(11 * b.r) + "px system-ui, sans-serif";
    ctx.fillText(spec.title, x, 9 * b.r);
    x += ctx.measureText(spec.title).width + 12 * b.r;
    ctx.font = Math.round(11 * b.r) + "px system-ui, sans-serif";
    const items = spec.series.filter((s) => this.data.columns[s.key]).map((s) => {
      const unit = (s.axis === "right" ? spec.right : spec.left).unit;
      const value = formatValue(this.data.valueAt(s.key, time));
      return {color: s.color, text: s.label + " " + value + (unit ? " " + unit : "")};
    });
    for (const m of spec.marks || []) items.push({color: m.color, text: m.label});
    for (const item of items) {
      ctx.fillStyle = item.color;
      ctx.fillRect(x, 6 * b.r, 10 * b.r, 6 * b.r);
      x += 13 * b.r;
      ctx.fillStyle = "#1d232b";
      ctx.fillText(item.text, x, 9 * b.r);
      x += ctx.measureText(item.text).width + 12 * b.r;
    }
  }
}

window.SbmbCharts = {Telemetry, TimeView, StripChart, formatValue};

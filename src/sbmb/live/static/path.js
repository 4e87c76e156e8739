// The ground path from above: the rear contact point's track (x_m north, up; y_m east, right, as the
// riding simulation reports it) and the bike as an arrow along its heading (heading_deg from north),
// scaled to fit the track with a metre grid. Rows without a position draw "no position".
"use strict";
(function () {
  const MIN_SPAN_M = 4;

  class PathView {
    constructor(canvas) {
      this.canvas = canvas;
    }

    // data: SbmbCharts.Telemetry; end: the time the view ends at (null: the newest row)
    draw(data) {
      const c = this.canvas, dpr = window.devicePixelRatio || 1;
      const w = c.clientWidth, h = c.clientHeight;
      if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
        c.width = Math.round(w * dpr);
        c.height = Math.round(h * dpr);
      }
      const g = c.getContext("2d");
      g.setTransform(dpr, 0, 0, dpr, 0, 0);
      g.clearRect(0, 0, w, h);
      const xs = data.columns.x_m, ys = data.columns.y_m;
      const points = [];
      if (xs && ys) {
        for (let i = 0; i < xs.length; i++) {
          if (typeof xs[i] === "number" && typeof ys[i] === "number") points.push([xs[i], ys[i], i]);
        }
      }
      g.fillStyle = "#6b7682";
      g.font = "12px system-ui, sans-serif";
      if (!points.length) {
        g.fillText("no position in the telemetry", 8, 18);
        return null;
      }
      let n0 = Infinity, n1 = -Infinity, e0 = Infinity, e1 = -Infinity;
      for (const [n, e] of points) {
        n0 = Math.min(n0, n); n1 = Math.max(n1, n);
        e0 = Math.min(e0, e); e1 = Math.max(e1, e);
      }
      const span = Math.max(MIN_SPAN_M, (n1 - n0) * 1.15, (e1 - e0) * 1.15);
      const scale = Math.min(w, h) / span, cn = (n0 + n1) / 2, ce = (e0 + e1) / 2;
      const px = (n, e) => [w / 2 + (e - ce) * scale, h / 2 - (n - cn) * scale];
      // a grid of 1, 2, 5 or 10 m
      const step = [1, 2, 5, 10, 20, 50].find((s) => s * scale >= 30) || 100;
      g.strokeStyle = "#dde3e9";
      g.lineWidth = 1;
      for (let e = Math.ceil((ce - w / 2 / scale) / step) * step; e <= ce + w / 2 / scale; e += step) {
        const [x] = px(cn, e);
        g.beginPath(); g.moveTo(x, 0); g.lineTo(x, h); g.stroke();
      }
      for (let n = Math.ceil((cn - h / 2 / scale) / step) * step; n <= cn + h / 2 / scale; n += step) {
        const [, y] = px(n, ce);
        g.beginPath(); g.moveTo(0, y); g.lineTo(w, y); g.stroke();
      }
      g.strokeStyle = "#2980b9";
      g.lineWidth = 2;
      g.beginPath();
      points.forEach(([n, e], k) => { const [x, y] = px(n, e); if (k) g.lineTo(x, y); else g.moveTo(x, y); });
      g.stroke();
      const [n, e, i] = points[points.length - 1];
      const heading = data.columns.heading_deg ? data.columns.heading_deg[i] : null;
      const [x, y] = px(n, e);
      g.fillStyle = "#c0392b";
      g.save();
      g.translate(x, y);
      g.rotate(((typeof heading === "number" ? heading : 0) * Math.PI) / 180);
      g.beginPath(); g.moveTo(0, -11); g.lineTo(6, 7); g.lineTo(-6, 7); g.closePath(); g.fill();
      g.restore();
      g.fillStyle = "#4a5561";
      g.fillText("N ↑  grid " + step + " m  ·  " + n.toFixed(1) + " m N, " + e.toFixed(1) + " m E", 6, h - 6);
      return {north_m: n, east_m: e, heading_deg: heading};
    }
  }

  window.SbmbPath = {PathView};
})();

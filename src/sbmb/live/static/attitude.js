// The bike's attitude in 3-D on a 2-D canvas: a few flat-shaded parts in the body frame FRD
// (x forward, y right, z down), turned by the attitude quaternion (w, x, y, z; body to NED), drawn in
// perspective over a ground grid, farthest faces first (painter's order; the parts are convex and
// apart, which is all it needs). Drag to orbit the camera.
"use strict";

function quatToMatrix(w, x, y, z) {
  const n = Math.hypot(w, x, y, z) || 1;
  w /= n; x /= n; y /= n; z /= n;
  return [
    [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ];
}
const apply = (m, p) => [
  m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2],
  m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2],
  m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2],
];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => { const n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; };

// ZYX Euler angles [rad] of a body-to-NED rotation matrix
function eulerZYX(m) {
  return {
    roll: Math.atan2(m[2][1], m[2][2]),
    pitch: Math.asin(Math.max(-1, Math.min(1, -m[2][0]))),
    yaw: Math.atan2(m[1][0], m[0][0]),
  };
}

function box(cx, cy, cz, sx, sy, sz, color) {
  const v = [];
  for (const dx of [-1, 1]) for (const dy of [-1, 1]) for (const dz of [-1, 1]) {
    v.push([cx + dx * sx / 2, cy + dy * sy / 2, cz + dz * sz / 2]);
  }
  const f = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
  return f.map((idx) => ({points: idx.map((i) => v[i]), color}));
}

// A disc of radius r centred at c in the plane spanned by unit vectors a, b; `n` segments.
function disc(c, a, b, r, color, n) {
  const points = [];
  for (let i = 0; i < n; i++) {
    const t = 2 * Math.PI * i / n;
    points.push([c[0] + r * (Math.cos(t) * a[0] + Math.sin(t) * b[0]),
                 c[1] + r * (Math.cos(t) * a[1] + Math.sin(t) * b[1]),
                 c[2] + r * (Math.cos(t) * a[2] + Math.sin(t) * b[2])]);
  }
  return {points, color};
}

// The bike in body coordinates [m]: origin on the ground under the frame, wheels in the x-z plane,
// the reaction wheel spinning about x on top; the front wheel turned by the steering angle.
function bikeFaces(steerRad) {
  const r = 0.1, wheelbase = 0.32, faces = [];
  faces.push(disc([-wheelbase / 2, 0, -r], [1, 0, 0], [0, 0, 1], r, "#2b2f36", 28));
  const cs = Math.cos(steerRad), sn = Math.sin(steerRad);
  faces.push(disc([wheelbase / 2, 0, -r], [cs, sn, 0], [0, 0, 1], r, "#2b2f36", 28));
  faces.push(...box(0, 0, -r - 0.02, wheelbase + 0.04, 0.035, 0.03, "#c0392b"));   // frame
  faces.push(...box(0, 0, -0.2, 0.03, 0.035, 0.15, "#c0392b"));                  // post
  faces.push(...box(wheelbase / 2, 0, -0.22, 0.02, 0.14, 0.015, "#59636f"));      // handlebar
  faces.push(disc([0.03, 0, -0.27], [0, 1, 0], [0, 0, 1], 0.085, "#d4a017", 32)); // reaction wheel
  faces.push(...box(0.005, 0, -0.27, 0.04, 0.04, 0.04, "#3b4654"));               // its motor
  return faces;
}

class AttitudeView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.azimuth = Math.PI - 0.6;  // camera behind the bike and to its right, looking forward
    this.elevation = 0.35;       // above the ground [rad]
    this.distance = 1.1;
    this.followYaw = true;
    this.draws = 0;
    let drag = null;
    canvas.addEventListener("mousedown", (e) => {
      drag = {x: e.clientX, y: e.clientY, az: this.azimuth, el: this.elevation};
    });
    window.addEventListener("mouseup", () => { drag = null; });
    window.addEventListener("mousemove", (e) => {
      if (!drag) return;
      this.azimuth = drag.az - (e.clientX - drag.x) * 0.01;
      this.elevation = Math.max(-0.1, Math.min(1.4, drag.el + (e.clientY - drag.y) * 0.01));
      if (this.last) this.draw(...this.last);
    });
  }
  // q: [w, x, y, z] body to NED (null: upright); steerRad: front wheel angle
  draw(q, steerRad) {
    this.last = [q, steerRad];
    const r = window.devicePixelRatio || 1;
    const w = Math.round(this.canvas.clientWidth * r), h = Math.round(this.canvas.clientHeight * r);
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    const ctx = this.ctx;
    let m = q ? quatToMatrix(q[0], q[1], q[2], q[3]) : quatToMatrix(1, 0, 0, 0);
    const angles = eulerZYX(m);
    if (this.followYaw) {  // turn the world by -yaw so the camera stays behind the bike
      const c = Math.cos(-angles.yaw), s = Math.sin(-angles.yaw);
      const rz = [[c, -s, 0], [s, c, 0], [0, 0, 1]];
      m = [0, 1, 2].map((i) => [0, 1, 2].map((j) =>
        rz[i][0] * m[0][j] + rz[i][1] * m[1][j] + rz[i][2] * m[2][j]));
    }
    const target = [0, 0, -0.15];
    const eye = [target[0] + this.distance * Math.cos(this.elevation) * Math.cos(this.azimuth),
                 target[1] + this.distance * Math.cos(this.elevation) * Math.sin(this.azimuth),
                 target[2] - this.distance * Math.sin(this.elevation)];
    const fwd = unit(sub(target, eye)), right = unit(cross(fwd, [0, 0, -1])), up = cross(right, fwd);
    const focal = 1.2 * Math.min(w, h);
    const project = (p) => {
      const d = sub(p, eye), depth = dot(d, fwd);
      if (depth <= 0.01) return null;
      return [w / 2 + focal * dot(d, right) / depth, h / 2 - focal * dot(d, up) / depth, depth];
    };
    ctx.clearRect(0, 0, w, h);
    // ground grid (NED z = 0), 0.1 m squares
    ctx.strokeStyle = "#c5ced8";
    ctx.lineWidth = r;
    for (let i = -8; i <= 8; i++) {
      for (const [a, b] of [[[i / 10, -0.8, 0], [i / 10, 0.8, 0]], [[-0.8, i / 10, 0], [0.8, i / 10, 0]]]) {
        const pa = project(a), pb = project(b);
        if (!pa || !pb) continue;
        ctx.beginPath(); ctx.moveTo(pa[0], pa[1]); ctx.lineTo(pb[0], pb[1]); ctx.stroke();
      }
    }
    const light = unit([-0.3, 0.4, -1]);
    const faces = [];
    for (const face of bikeFaces(steerRad || 0)) {
      const world = face.points.map((p) => apply(m, p));
      const screen = world.map(project);
      if (screen.some((p) => p === null)) continue;
      let normal = unit(cross(sub(world[1], world[0]), sub(world[2], world[0])));
      const centre = world.reduce((acc, p) => [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]], [0, 0, 0])
        .map((v) => v / world.length);
      if (dot(normal, sub(centre, eye)) > 0) normal = normal.map((v) => -v);  // the side facing the camera
      const depth = screen.reduce((acc, p) => acc + p[2], 0) / screen.length;
      faces.push({screen, depth, shade: 0.55 + 0.45 * Math.max(0, -dot(normal, light)), color: face.color});
    }
    faces.sort((a, b) => b.depth - a.depth);
    for (const f of faces) {
      ctx.fillStyle = shadeColor(f.color, f.shade);
      ctx.beginPath();
      ctx.moveTo(f.screen[0][0], f.screen[0][1]);
      for (const p of f.screen.slice(1)) ctx.lineTo(p[0], p[1]);
      ctx.closePath();
      ctx.fill();
    }
    this.draws += 1;
    return angles;
  }
}

function shadeColor(hex, k) {
  const n = parseInt(hex.slice(1), 16);
  const c = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) => Math.round(v * k));
  return "rgb(" + c.join(",") + ")";
}

window.SbmbAttitude = {AttitudeView, quatToMatrix, eulerZYX};

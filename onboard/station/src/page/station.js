// The operator station's page (annex C): video inside the DoA colour bar, RSS as percent and
// bars, SIGNAL LOST, the path and radio map inset, keyboard and gamepad control in tank or free
// look (FLC). Speaks the WebSocket protocol of teleop_contract.md.
"use strict";

const DEG = Math.PI / 180;
// Robot-frame bearings of the corner adapters FR, FL, BR, BL (DoaReport.corner_rss_dbm order).
const CORNER_BEARINGS = [-45 * DEG, 45 * DEG, -135 * DEG, 135 * DEG];
const COMMAND_RATE_HZ = Number(document.body.dataset.commandRateHz) || 20;
// Stick dead zone, our choice: worn sticks rest a few percent off centre.
const DEAD_ZONE = 0.15;

const params = new URLSearchParams(location.search);
const token = params.get("token") || "";

const state = {
  link: false,
  doa: null,
  pan: 0, // camera pan of the newest frame header, rad (CCW +)
  mode: "tank",
  path: [], // [x, y] of RobotState poses
  pose: null,
  radio: [], // [x, y, rss dBm]
  frameTimes: [],
  framesReceived: 0,
  commandsSent: 0,
  lastCommand: null,
  rendered: 0,
};

// ---- RSS mapping -------------------------------------------------------------------------
// Percent of a dBm value: 2 × (dBm + 100) clamped to 0..100, i.e. -100 dBm is 0 %, -50 dBm is
// 100 % (our choice: the span where WiFi goes from unusable to excellent).
function rssPercent(dbm) {
  if (dbm === null || dbm === undefined || !isFinite(dbm)) return null;
  return Math.max(0, Math.min(100, 2 * (dbm + 100)));
}

// Red (t = 0) to green (t = 1), linear in both channels.
function redGreen(t) {
  const u = Math.max(0, Math.min(1, t));
  return [Math.round(255 * (1 - u)), Math.round(255 * u), 0];
}

function wrap2pi(a) {
  const t = a % (2 * Math.PI);
  return t < 0 ? t + 2 * Math.PI : t;
}

// ---- The colour bar (annex C §3.3) --------------------------------------------------------
// RSS at a camera-frame bearing: linear in bearing between the two neighbouring corner
// adapters, whose camera-frame bearings are their robot-frame ones minus the pan.
function rssAt(bearing) {
  const d = state.doa;
  if (!d || !d.corner_rss_dbm) return null;
  const corners = [];
  d.corner_rss_dbm.forEach((r, i) => {
    if (r !== null && isFinite(r)) corners.push([CORNER_BEARINGS[i] - state.pan, r]);
  });
  if (corners.length === 0) return null;
  if (corners.length === 1) return corners[0][1];
  let prev = null, next = null, dPrev = Infinity, dNext = Infinity;
  for (const [a, r] of corners) {
    const behind = wrap2pi(bearing - a); // how far the corner is clockwise of the bearing
    const ahead = wrap2pi(a - bearing);
    if (behind < dPrev) { dPrev = behind; prev = r; }
    if (ahead < dNext) { dNext = ahead; next = r; }
  }
  if (dPrev + dNext === 0) return prev;
  return prev + (next - prev) * (dPrev / (dPrev + dNext));
}

// Colour at a camera-frame bearing: green towards the highest corner RSS, red towards the
// lowest, linear in between; grey without a report.
function colourAt(bearing) {
  const d = state.doa;
  const r = rssAt(bearing);
  if (r === null) return [90, 90, 90];
  const valid = d.corner_rss_dbm.filter((v) => v !== null && isFinite(v));
  const lo = Math.min(...valid), hi = Math.max(...valid);
  return redGreen(hi > lo ? (r - lo) / (hi - lo) : 0.5);
}

const bar = document.getElementById("colour-bar");
const video = document.getElementById("video");
const view = document.getElementById("view");

// The bar fills the view's padding: from the view's edge to the video's.
function barThickness() {
  return Math.max(4, video.offsetLeft);
}

// The border's bearings: top = ahead (+45° at the left corner to -45° at the right), right =
// -45°..-135°, bottom = -135°..-225° (= +135°), left = +135°..+45°; linear along each edge.
function drawBar() {
  const w = Math.round(view.clientWidth), h = Math.round(view.clientHeight);
  if (bar.width !== w || bar.height !== h) { bar.width = w; bar.height = h; }
  const ctx = bar.getContext("2d");
  const t = barThickness();
  // Odd, so the middle segment of each edge is centred on its midpoint's bearing.
  const steps = 97;
  const rgb = (c) => `rgb(${c[0]},${c[1]},${c[2]})`;
  ctx.clearRect(0, 0, w, h);
  // Corners: the diagonal bearings.
  ctx.fillStyle = rgb(colourAt(45 * DEG)); ctx.fillRect(0, 0, t, t);
  ctx.fillStyle = rgb(colourAt(-45 * DEG)); ctx.fillRect(w - t, 0, t, t);
  ctx.fillStyle = rgb(colourAt(-135 * DEG)); ctx.fillRect(w - t, h - t, t, t);
  ctx.fillStyle = rgb(colourAt(135 * DEG)); ctx.fillRect(0, h - t, t, t);
  const iw = w - 2 * t, ih = h - 2 * t;
  for (let i = 0; i < steps; i++) {
    const u0 = i / steps, u1 = (i + 1) / steps, um = (i + 0.5) / steps;
    const x0 = t + Math.floor(u0 * iw), x1 = t + Math.ceil(u1 * iw);
    const y0 = t + Math.floor(u0 * ih), y1 = t + Math.ceil(u1 * ih);
    ctx.fillStyle = rgb(colourAt((45 - 90 * um) * DEG)); // top, left to right
    ctx.fillRect(x0, 0, x1 - x0, t);
    ctx.fillStyle = rgb(colourAt((-45 - 90 * um) * DEG)); // right, top to bottom
    ctx.fillRect(w - t, y0, t, y1 - y0);
    ctx.fillStyle = rgb(colourAt((-135 - 90 * um) * DEG)); // bottom, right to left
    ctx.fillRect(w - t - (x1 - t), h - t, x1 - x0, t);
    ctx.fillStyle = rgb(colourAt((135 - 90 * um) * DEG)); // left, bottom to top
    ctx.fillRect(0, h - t - (y1 - t), t, y1 - y0);
  }
  // The probes report what was drawn, read back from the canvas at the edge midpoints.
  for (const edge of ["top", "right", "bottom", "left"]) {
    const el = document.getElementById("bar-" + edge);
    const p = pixelAt(edge);
    el.dataset.rgb = p.join(",");
    el.dataset.expectedRgb = colourAt(Number(el.dataset.bearingDeg) * DEG).join(",");
  }
}

// The drawn colour at an edge's midpoint (tests read it).
function pixelAt(edge) {
  const t = barThickness(), w = bar.width, h = bar.height;
  const at = { top: [w / 2, t / 2], bottom: [w / 2, h - t / 2], left: [t / 2, h / 2], right: [w - t / 2, h / 2] }[edge];
  const px = bar.getContext("2d").getImageData(Math.floor(at[0]), Math.floor(at[1]), 1, 1).data;
  return [px[0], px[1], px[2]];
}

let barScheduled = false;
let doaToReport = null;
function scheduleBar(reportDoa) {
  if (reportDoa) doaToReport = state.doa ? state.doa.seq : null;
  if (barScheduled) return;
  barScheduled = true;
  requestAnimationFrame(() => {
    barScheduled = false;
    drawBar();
    if (doaToReport !== null) {
      const ns = Math.round((performance.timeOrigin + performance.now()) * 1e6);
      send({ type: "rendered", topic: "doa", seq: doaToReport, rendered_unix_ns: ns });
      doaToReport = null;
      state.rendered++;
    }
  });
}
window.addEventListener("resize", () => scheduleBar(false));
scheduleBar(false); // grey until the first report

// ---- RSS as percent and bars ------------------------------------------------------------
function showRss(dbm) {
  const pct = rssPercent(dbm);
  document.getElementById("rss-pct").textContent = pct === null ? "--%" : `${Math.round(pct)}%`;
  const bars = pct === null ? 0 : Math.ceil(pct / 20);
  const el = document.getElementById("rss-bars");
  el.dataset.bars = String(bars);
  [...el.children].forEach((b, i) => b.classList.toggle("on", i < bars));
}

// ---- Link --------------------------------------------------------------------------------
function showLink(up) {
  state.link = up;
  document.getElementById("signal-lost").classList.toggle("shown", !up);
  document.getElementById("link-state").textContent = up ? "link up" : "link lost";
}
showLink(false); // until the station says otherwise

// ---- Video -------------------------------------------------------------------------------
let videoUrl = null;
function showFrame(blob) {
  const url = URL.createObjectURL(new Blob([blob], { type: "image/jpeg" }));
  const old = videoUrl;
  videoUrl = url;
  video.src = url;
  if (old) URL.revokeObjectURL(old);
  const now = performance.now();
  state.framesReceived++;
  if (firstFrame === null) firstFrame = now;
  state.frameTimes.push(now);
  while (state.frameTimes.length && now - state.frameTimes[0] > 5000) state.frameTimes.shift();
}

// Frames per second the page received over the last 5 s (or since the first frame, when that
// is shorter); falls to 0 when the video stops.
let firstFrame = null;
function videoFps() {
  const now = performance.now();
  const ft = state.frameTimes;
  while (ft.length && now - ft[0] > 5000) ft.shift();
  if (firstFrame === null || ft.length === 0) return 0;
  return ft.length / (Math.min(5000, Math.max(now - firstFrame, 1)) / 1000);
}
setInterval(() => {
  document.getElementById("video-fps").textContent = `${videoFps().toFixed(1)} fps`;
  document.getElementById("sent").textContent = `${state.commandsSent} commands`;
}, 500);

// ---- Inset: path and radio map ------------------------------------------------------------
const inset = document.getElementById("inset");
let insetScheduled = false;
function scheduleInset() {
  if (insetScheduled) return;
  insetScheduled = true;
  requestAnimationFrame(() => { insetScheduled = false; drawInset(); });
}
function drawInset() {
  const ctx = inset.getContext("2d");
  const W = inset.width, H = inset.height;
  ctx.clearRect(0, 0, W, H);
  const pts = state.path.concat(state.radio);
  if (pts.length === 0) return;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const p of pts) { x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]); y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]); }
  const margin = 1; // m
  const span = Math.max(x1 - x0, y1 - y0) + 2 * margin;
  const s = (Math.min(W, H) - 10) / span;
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const px = (x) => W / 2 + (x - cx) * s, py = (y) => H / 2 - (y - cy) * s; // y up
  for (const [x, y, r] of state.radio) {
    const c = redGreen((rssPercent(r) || 0) / 100);
    ctx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
    ctx.beginPath(); ctx.arc(px(x), py(y), 3, 0, 2 * Math.PI); ctx.fill();
  }
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 1.5;
  ctx.beginPath();
  state.path.forEach(([x, y], i) => (i ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y))));
  ctx.stroke();
  if (state.pose) {
    const { x, y, yaw } = state.pose;
    ctx.fillStyle = "#4af";
    ctx.beginPath();
    ctx.moveTo(px(x) + 9 * Math.cos(yaw), py(y) - 9 * Math.sin(yaw));
    ctx.lineTo(px(x) + 6 * Math.cos(yaw + 2.5), py(y) - 6 * Math.sin(yaw + 2.5));
    ctx.lineTo(px(x) + 6 * Math.cos(yaw - 2.5), py(y) - 6 * Math.sin(yaw - 2.5));
    ctx.fill();
  }
}

// ---- WebSocket ------------------------------------------------------------------------------
let ws = null;
function send(msg) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg));
}

function onText(m) {
  switch (m.topic) {
    case "link":
      showLink(m.up);
      break;
    case "doa":
      state.doa = m.data;
      showRss(m.data.centre_rss_dbm);
      scheduleBar(true);
      break;
    case "camera_frame":
      if (m.data && typeof m.data.pan_rad === "number" && m.data.pan_rad !== state.pan) {
        state.pan = m.data.pan_rad;
        scheduleBar(false);
      }
      break;
    case "robot_state": {
      const p = m.data.pose;
      state.pose = p;
      const last = state.path[state.path.length - 1];
      // 2 cm between stored points, our choice: a smooth line without thousands of duplicates.
      if (!last || Math.hypot(p.x - last[0], p.y - last[1]) > 0.02) state.path.push([p.x, p.y]);
      if (state.path.length > 10000) state.path.shift();
      scheduleInset();
      break;
    }
    case "radio_sample": {
      const d = m.data;
      const i = d.link_adapter;
      const r = i < d.count && d.status[i] === 0 ? d.rss_dbm[i] : null;
      if (r !== null && isFinite(r)) {
        state.radio.push([d.pose.x, d.pose.y, r]);
        if (state.radio.length > 5000) state.radio.shift();
        scheduleInset();
      }
      break;
    }
    default:
      break;
  }
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${scheme}//${location.host}/ws?token=${encodeURIComponent(token)}`);
  ws.binaryType = "blob";
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") onText(JSON.parse(ev.data));
    else showFrame(ev.data);
  };
  ws.onclose = () => {
    // The station itself is gone: the robot cannot be reached either.
    showLink(false);
    setTimeout(connect, 1000);
  };
}
connect();

// ---- Control (annex C §3.1) -------------------------------------------------------------------
const KEYS = {
  w: "fwd", arrowup: "fwd", s: "back", arrowdown: "back",
  a: "left", arrowleft: "left", d: "right", arrowright: "right",
  q: "panLeft", e: "panRight",
};
const held = new Set(); // actions whose key is down
const tapped = new Set(); // actions pressed since the last command (a tap shorter than a tick)
let stopped = false;

function setMode(mode) {
  state.mode = mode;
  const el = document.getElementById("mode");
  el.dataset.mode = mode;
  el.textContent = mode === "flc" ? "FREE LOOK (FLC)" : "TANK";
}

window.addEventListener("keydown", (e) => {
  const k = e.key.toLowerCase();
  if (k === "m") {
    if (!e.repeat) setMode(state.mode === "tank" ? "flc" : "tank");
    e.preventDefault();
    return;
  }
  if (k === " ") {
    held.clear(); tapped.clear();
    stopped = true;
    moving = false;
    sendCommand({ forward: 0, turn: 0, pan: 0 });
    e.preventDefault();
    return;
  }
  const action = KEYS[k];
  if (!action) return;
  e.preventDefault();
  held.add(action); tapped.add(action);
  stopped = false;
  if (performance.now() - lastSent >= 1000 / COMMAND_RATE_HZ) tick();
});
window.addEventListener("keyup", (e) => {
  const action = KEYS[e.key.toLowerCase()];
  if (action) held.delete(action);
});
// A key released while the page had no focus would stay held.
window.addEventListener("blur", () => held.clear());

let pad = { lx: 0, ly: 0, rx: 0, ry: 0 };
// The standard mapping's bottom face button (A, cross) switches the mode, on its press.
const PAD_MODE_BUTTON = 0;
let padModeWasDown = false;
let padWasActive = false;
function dead(v) { return Math.abs(v) < DEAD_ZONE ? 0 : v; }
// The Gamepad API is polled, not evented: read it every animation frame.
function pollGamepad() {
  const pads = navigator.getGamepads ? navigator.getGamepads() : [];
  const gp = [...pads].find((p) => p && p.connected);
  pad = gp
    ? { lx: dead(gp.axes[0] || 0), ly: dead(gp.axes[1] || 0), rx: dead(gp.axes[2] || 0), ry: dead(gp.axes[3] || 0) }
    : { lx: 0, ly: 0, rx: 0, ry: 0 };
  const modeDown = !!(gp && gp.buttons && gp.buttons[PAD_MODE_BUTTON] && gp.buttons[PAD_MODE_BUTTON].pressed);
  if (modeDown && !padModeWasDown) setMode(state.mode === "tank" ? "flc" : "tank");
  padModeWasDown = modeDown;
  // A stick leaving its centre after a stop (space) drives again; one held through it does not.
  const padActive = !!(pad.lx || pad.ly || pad.rx);
  if (padActive && !padWasActive) stopped = false;
  padWasActive = padActive;
  requestAnimationFrame(pollGamepad);
}
requestAnimationFrame(pollGamepad);

function clamp1(v) { return Math.max(-1, Math.min(1, v)); }

// Keys and sticks into (forward, turn, pan); left and counter-clockwise are positive.
function inputs() {
  const on = (a) => held.has(a) || tapped.has(a);
  const f = (on("fwd") ? 1 : 0) - (on("back") ? 1 : 0) - pad.ly; // stick up is negative
  const side = (on("left") ? 1 : 0) - (on("right") ? 1 : 0) - pad.lx;
  const pan = (on("panLeft") ? 1 : 0) - (on("panRight") ? 1 : 0) - pad.rx;
  if (state.mode === "flc") {
    // Free look: turning is panning the view; the base follows the camera on its own.
    return { forward: clamp1(f), turn: 0, pan: clamp1(pan + side) };
  }
  return { forward: clamp1(f), turn: clamp1(side), pan: clamp1(pan) };
}

let lastSent = -Infinity;
let moving = false;
function sendCommand(c) {
  send({ type: "command", mode: state.mode, forward: c.forward, turn: c.turn, pan: c.pan });
  state.commandsSent++;
  state.lastCommand = { mode: state.mode, ...c };
  lastSent = performance.now();
}

// At the command rate while any input is non-zero, then one zero command.
function tick() {
  const c = stopped ? { forward: 0, turn: 0, pan: 0 } : inputs();
  tapped.clear();
  if (c.forward || c.turn || c.pan) {
    sendCommand(c);
    moving = true;
  } else if (moving) {
    sendCommand({ forward: 0, turn: 0, pan: 0 });
    moving = false;
  }
}
setInterval(() => {
  if (performance.now() - lastSent >= 1000 / COMMAND_RATE_HZ - 2) tick();
}, 1000 / COMMAND_RATE_HZ);

// For tests and the curious: the page's state and the colour bar at a bearing (degrees,
// camera frame).
window.station = {
  state,
  colourAt: (deg) => colourAt(deg * DEG),
  rssAt: (deg) => rssAt(deg * DEG),
  pixelAt,
  videoFps,
};

// The live view: a Foxglove WebSocket client (subprotocol foxglove.sdk.v1, which
// foxglove-sdk's server accepts; the spec's older name too, for other servers) that subscribes to the node's scene channel and draws each frame on a
// 2D canvas. Plain browser JavaScript: no build step, no library, nothing fetched but
// config.json from this page's server and the frames from the node's WebSocket.
"use strict";

const TRACE_S = 20;          // the pressure trace's window
const STALE_AFTER_MS = 1500; // no frame this long: the connection or the node is gone
const MESSAGE_DATA = 1;      // binary opcode; then u32 subscription id, u64 log time
const PAYLOAD_OFFSET = 13;
const COLORS = { free: "#3f7fe0", locked: "#8a4fbf", palm: "#666", object: "#a0703a",
                 contact: "#2e9e44", fingers: "#e02020" };

// What the test and the curious read: frames in, frames drawn, the last frame.
const live = window.live = { framesIn: 0, framesDrawn: 0, fps: 0, last: null,
                             lastAt: 0, connected: false, error: null };
const trace = [];  // [t_s, pressure_kpa, setpoint_kpa]
let pending = null;
let drawnAt = [];


function el(id) { return document.getElementById(id); }

async function start() {
  const config = await (await fetch("config.json")).json();
  const host = location.hostname.includes(":") ? `[${location.hostname}]` : location.hostname;
  connect(`ws://${host}:${config.ws_port}/`, config.scene_topic);
}

function connect(url, topic) {
  const ws = new WebSocket(url, ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  const decoder = new TextDecoder();
  ws.onopen = () => { live.connected = true; el("connection").textContent = "connected"; };
  ws.onclose = () => {
    live.connected = false;
    el("connection").textContent = "disconnected; retrying";
    setTimeout(() => connect(url, topic), 1000);
  };
  ws.onmessage = (event) => {
    if (typeof event.data === "string") {
      const msg = JSON.parse(event.data);
      if (msg.op === "advertise") {
        for (const ch of msg.channels) {
          if (ch.topic === topic) {
            ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: ch.id }] }));
          }
        }
      }
      return;
    }
    const view = new DataView(event.data);
    if (view.getUint8(0) !== MESSAGE_DATA) return;
    try {
      pending = JSON.parse(decoder.decode(new Uint8Array(event.data, PAYLOAD_OFFSET)));
    } catch (err) {
      live.error = String(err);
      return;
    }
    live.framesIn += 1;
    live.lastAt = performance.now();
    draw();
  };
}

// Each frame is drawn as it arrives: the node already sends at most frame_rate_hz (50)
// of them. Not on requestAnimationFrame, whose rate a busy compositor sets (headless
// Chromium on this loaded 2-core machine: about 20 a second, measured).
function draw() {
  if (pending === null) return;
  const f = pending;
  pending = null;
  live.last = f;
  const now = performance.now();
  drawnAt.push(now);
  drawnAt = drawnAt.filter((t) => now - t < 1000);
  live.fps = drawnAt.length;
  live.framesDrawn += 1;
  const t = now / 1000;
  if (f.pressure_kpa !== null) trace.push([t, f.pressure_kpa, f.setpoint_kpa]);
  while (trace.length && t - trace[0][0] > TRACE_S) trace.shift();
  drawScene(f);
  drawTrace(t);
  drawText(f);
  el("rate").textContent = `${live.fps} frames/s`;
}

// The palm frame (x across, y up, m) onto the canvas: the fingers' extent plus a margin.
function viewOf(f, canvas) {
  let xs = [-0.05, 0.05], ys = [-0.01, 0.1];
  for (const finger of f.fingers) for (const b of finger) {
    xs.push(b[0] - b[3], b[0] + b[3]); ys.push(b[1] - b[3], b[1] + b[3]);
  }
  const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys)) * 1.15;
  const scale = Math.min(canvas.width, canvas.height) / span;
  const cx = (Math.max(...xs) + Math.min(...xs)) / 2, cy = (Math.max(...ys) + Math.min(...ys)) / 2;
  return (x, y) => [canvas.width / 2 + (x - cx) * scale, canvas.height / 2 - (y - cy) * scale, scale];
}

function box(ctx, at, x, y, angle, w, h, color) {
  const [px, py, s] = at(x, y);
  ctx.save();
  ctx.translate(px, py);
  ctx.rotate(-angle);
  ctx.fillStyle = color;
  ctx.fillRect(-w * s / 2, -h * s / 2, w * s, h * s);
  ctx.restore();
}

function drawScene(f) {
  const canvas = el("scene"), ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const at = viewOf(f, canvas);
  if (f.palm) box(ctx, at, 0, 0, 0, f.palm[0], Math.max(f.palm[1], 0.002), COLORS.palm);
  for (const finger of f.fingers) for (const b of finger) {
    box(ctx, at, b[0], b[1], b[2], b[3] * 0.96, b[4], b[5] ? COLORS.locked : COLORS.free);
  }
  drawObject(ctx, at, f.object);
  for (const c of f.contacts) {
    const [x0, y0] = at(c[0], c[1]), [x1, y1] = at(c[2], c[3]);
    ctx.strokeStyle = ctx.fillStyle = c[4] ? COLORS.fingers : COLORS.contact;
    ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(x0, y0, 4, 0, 2 * Math.PI); ctx.fill();
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
    const a = Math.atan2(y1 - y0, x1 - x0);
    ctx.beginPath();
    ctx.moveTo(x1, y1);
    ctx.lineTo(x1 - 8 * Math.cos(a - 0.4), y1 - 8 * Math.sin(a - 0.4));
    ctx.lineTo(x1 - 8 * Math.cos(a + 0.4), y1 - 8 * Math.sin(a + 0.4));
    ctx.fill();
  }
}

function drawObject(ctx, at, o) {
  if (!o) return;
  ctx.fillStyle = ctx.strokeStyle = COLORS.object;
  ctx.globalAlpha = 0.8;
  if (o.kind === "round") {
    const [x, y, s] = at(o.x, o.y);
    ctx.beginPath(); ctx.arc(x, y, o.size[0] * s / 2, 0, 2 * Math.PI); ctx.fill();
  } else if (o.kind === "box") {
    box(ctx, at, o.x, o.y, o.angle, o.size[0], o.size[1], COLORS.object);
  } else {
    const c = Math.cos(o.angle), s = Math.sin(o.angle);
    ctx.lineWidth = 2;
    for (const poly of o.outline) {
      ctx.beginPath();
      poly.forEach(([px, py], i) => {
        const [x, y] = at(o.x + c * px - s * py, o.y + s * px + c * py);
        if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      });
      ctx.stroke();
    }
  }
  ctx.globalAlpha = 1;
}

function drawTrace(t) {
  const canvas = el("trace"), ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const top = Math.max(50, ...trace.map((p) => Math.max(p[1], p[2] || 0))) * 1.1;
  const x = (ts) => canvas.width * (1 - (t - ts) / TRACE_S);
  const y = (kpa) => canvas.height * (1 - kpa / top);
  ctx.fillStyle = "#999";
  ctx.fillText(`${top.toFixed(0)} kPa`, 4, 12);
  for (const [col, dash, color] of [[1, [], "#1565c0"], [2, [6, 4], "#ef6c00"]]) {
    ctx.strokeStyle = color; ctx.setLineDash(dash); ctx.lineWidth = 2;
    ctx.beginPath();
    trace.forEach((p, i) => {
      if (p[col] === null) return;
      if (i) ctx.lineTo(x(p[0]), y(p[col])); else ctx.moveTo(x(p[0]), y(p[col]));
    });
    ctx.stroke();
  }
  ctx.setLineDash([]);
}

function kpa(v) { return v === null ? "-" : `${v.toFixed(1)} kPa`; }

function drawText(f) {
  el("mode").textContent = f.mode === null ? "-" : f.mode + (f.tendon_moving ? " (lock moving)" : "");
  el("folds").textContent = f.free_folds === null ? "-" : `${f.free_folds} free, ${f.locked_folds} locked`;
  el("pressure").textContent = kpa(f.pressure_kpa);
  el("setpoint").textContent = kpa(f.setpoint_kpa);
  el("grasp").textContent = `${f.grasp_force_n.toFixed(2)} N`;
  el("fingerforce").textContent = `${f.finger_force_n.toFixed(2)} N`;
  el("contacts").textContent = `${f.contacts.filter((c) => !c[4]).length} on the object, ` +
    `${f.contacts.filter((c) => c[4]).length} between the fingers`;
  el("faults").textContent = f.faults.length ? f.faults.join(", ") : "none";
  el("faults").classList.toggle("active", f.faults.length > 0);
  el("warnings").textContent = f.warnings.length ? f.warnings.join("; ") : "none";
  el("warnings").classList.toggle("active", f.warnings.length > 0);
  markStale();
}

// Stale when the node says so (no joint states) or when no frame comes at all.
function markStale() {
  const quiet = performance.now() - live.lastAt > STALE_AFTER_MS;
  const stale = quiet || (live.last !== null && live.last.stale);
  document.body.classList.toggle("stale", stale);
  live.stale = stale;
  el("stale-why").textContent = quiet ? "no frames from the live node" : "the node hears none";
}

setInterval(markStale, 250);
start().catch((err) => { live.error = String(err); el("connection").textContent = `error: ${err}`; });

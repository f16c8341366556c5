"use strict";
// forage replay: draws a recorded run on a <canvas> from the data embedded in this page.
// World coordinates are metres with y up; screen coordinates are CSS pixels with y down.
(() => {
  const DATA = JSON.parse(document.getElementById("forage-data").textContent);
  const meta = DATA.meta;
  const style = DATA.style;
  const N = meta.robots;
  const K = meta.samples;
  const M = meta.targets;
  const TAU = 2 * Math.PI;
  const HALF = meta.arenaSize / 2;
  const CARRIED = meta.stateNames.indexOf("carried");
  const DELIVERED = meta.stateNames.indexOf("delivered");
  const TARGET_DRAW_ORDER = [DELIVERED, 0, 1, 2, CARRIED];  // later states are drawn on top
  const SPEEDS = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];
  const TRAIL_CHOICES = [[10, "10 s"], [30, "30 s"], [60, "1 min"], [120, "2 min"], [300, "5 min"], [Infinity, "whole run"]];
  const ICONS = {
    play: '<svg viewBox="0 0 16 16"><path d="M4 2v12l10-6z"/></svg>',
    pause: '<svg viewBox="0 0 16 16"><rect x="3" y="2" width="3.5" height="12"/><rect x="9.5" y="2" width="3.5" height="12"/></svg>',
  };
  const TRAIL_BUCKETS = 6;  // a trail fades in this many steps of opacity
  const MAX_INCREMENTAL_TARGETS = 4000;  // more changes than this redraw the whole target layer
  const ARRAY_TYPES = {
    int16: Int16Array, uint8: Uint8Array, int32: Int32Array, float32: Float32Array, float64: Float64Array,
  };
  const LAYERS = [
    ["targets", "targets", true],
    ["robots", "robots", true],
    ["trails", "trails", true],
    ["labels", "labels", N <= 20],
    ["plan", "search plan", N <= 20],
    ["regions", "regions", N <= 20, meta.regions !== null],
    ["sectors", "claimed sectors", true, meta.hasSectors],
    ["camera", "camera view", false],
    ["grid", "grid", true],
  ];

  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const context = canvas.getContext("2d");
  const sceneLayer = document.createElement("canvas");  // what changes rarely: arena, plan, targets
  const curveLayer = document.createElement("canvas");

  const state = {
    time: 0,
    playing: false,
    speed: 10,
    followed: -1,  // 0-based robot index, -1 = none
    colourKey: meta.defaultColourKey,
    trailSeconds: N <= 10 ? 120 : N <= 100 ? 30 : 10,  // long trails of a swarm cost frames
    layers: {},
    frames: 0,
    firstFrameMs: null,
  };
  const view = { x: 0, y: 0, scale: 1, width: 1, height: 1, dpr: 1 };
  let data = null;  // the decoded arrays, once loaded
  let sceneStale = true;  // the scene layer must be redrawn whole (else only changed targets)
  let needsDraw = true;
  let lastFrameMs = null;
  let lastPanelUpdateMs = -Infinity;
  let resolveReady;
  const ready = new Promise((resolve) => { resolveReady = resolve; });

  // ------------------------------------------------------------------------------- data
  function base64Bytes(text) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text);
    const binary = atob(text);
    const bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
    return bytes;
  }

  async function unpack(packed) {
    const stream = new Blob([base64Bytes(packed.data)]).stream()
      .pipeThrough(new DecompressionStream("deflate"));
    return new ARRAY_TYPES[packed.dtype](await new Response(stream).arrayBuffer());
  }

  // Robot-major int16 differences -> sample-major values (index k * N + r), times `scale`.
  function restoreSamples(deltas, scale) {
    const out = new Float32Array(K * N);
    for (let r = 0; r < N; r++) {
      let value = 0;
      for (let k = 0; k < K; k++) {
        value = ((value + deltas[r * K + k]) << 16) >> 16;  // int16 wrap-around, as written
        out[k * N + r] = value * scale;
      }
    }
    return out;
  }

  function scaled(values, scale) {
    const out = new Float32Array(values.length);
    for (let i = 0; i < values.length; i++) out[i] = values[i] * scale;
    return out;
  }

  async function load() {
    if (typeof DecompressionStream === "undefined") {
      throw new Error("this browser cannot read the embedded data (it needs DecompressionStream: " +
        "Chrome 80, Firefox 113, Safari 16.4 or later)");
    }
    const names = Object.keys(DATA.arrays);
    const arrays = await Promise.all(names.map((name) => unpack(DATA.arrays[name])));
    const raw = Object.fromEntries(names.map((name, i) => [name, arrays[i]]));
    const d = {
      times: raw.times,
      x: restoreSamples(raw.x, meta.positionScale),
      y: restoreSamples(raw.y, meta.positionScale),
      theta: restoreSamples(raw.theta, meta.angleScale),
      mode: raw.mode, role: raw.role, carried: raw.carried,  // robot-major: [r * K + k]
      targetX: scaled(raw.targetX, meta.positionScale),
      targetY: scaled(raw.targetY, meta.positionScale),
      eventTime: raw.eventTime, eventTarget: raw.eventTarget,
      eventState: raw.eventState, eventRobot: raw.eventRobot,
      sectorTime: raw.sectorTime, sectorBearing: raw.sectorBearing, sectorOffsets: raw.sectorOffsets,
      planX: scaled(raw.planX, meta.positionScale),
      planY: scaled(raw.planY, meta.positionScale),
      planOffsets: raw.planOffsets,
    };
    // The state each event replaced, so that stepping back can undo events one by one.
    const current = new Uint8Array(M);
    d.previousState = new Uint8Array(d.eventState.length);
    for (let e = 0; e < d.eventState.length; e++) {
      d.previousState[e] = current[d.eventTarget[e]];
      current[d.eventTarget[e]] = d.eventState[e];
    }
    d.deliveryTimes = d.eventTime.filter((_, e) => d.eventState[e] === DELIVERED);
    d.targetState = new Uint8Array(M);
    d.appliedEvents = 0;
    d.pending = [];  // targets changed since the target layer was drawn
    d.rolesPresent = [...new Set(d.role)].sort();
    d.pose = { x: new Float32Array(N), y: new Float32Array(N), theta: new Float32Array(N), sample: 0 };
    d.distance = null;  // cumulative distance of the followed robot, per sample
    return d;
  }

  // ---------------------------------------------------------------------------- queries
  // Number of entries of sorted `values[lo:hi]` that are <= t, plus lo.
  function upperBound(values, t, lo = 0, hi = values.length) {
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (values[mid] <= t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  function sampleIndex(t) {
    return Math.max(0, upperBound(data.times, t) - 1);
  }

  function wrapAngle(angle) {
    return angle - TAU * Math.round(angle / TAU);
  }

  function updatePoses(t) {
    const { times, x, y, theta } = data;
    const pose = data.pose;
    pose.sample = sampleIndex(t);
    const k0 = Math.min(pose.sample, Math.max(0, K - 2));
    const k1 = Math.min(k0 + 1, K - 1);
    const span = times[k1] - times[k0];
    const f = span > 0 ? Math.min(1, Math.max(0, (t - times[k0]) / span)) : 0;
    for (let r = 0; r < N; r++) {
      const a = k0 * N + r;
      const b = k1 * N + r;
      pose.x[r] = x[a] + f * (x[b] - x[a]);
      pose.y[r] = y[a] + f * (y[b] - y[a]);
      pose.theta[r] = theta[a] + f * wrapAngle(theta[b] - theta[a]);
    }
  }

  function robotCode(array, r) {
    return array[r * K + data.pose.sample];
  }

  // Apply or undo target events up to time t; remember which targets changed.
  function syncTargets(t) {
    const goal = upperBound(data.eventTime, t);
    const { eventTarget, eventState, previousState, targetState, pending } = data;
    while (data.appliedEvents < goal) {
      const e = data.appliedEvents++;
      targetState[eventTarget[e]] = eventState[e];
      if (pending.length <= MAX_INCREMENTAL_TARGETS) pending.push(eventTarget[e]);
    }
    while (data.appliedEvents > goal) {
      const e = --data.appliedEvents;
      targetState[eventTarget[e]] = previousState[e];
      if (pending.length <= MAX_INCREMENTAL_TARGETS) pending.push(eventTarget[e]);
    }
    if (pending.length > MAX_INCREMENTAL_TARGETS) sceneStale = true;
  }

  function sectorBearing(r, t) {
    const lo = data.sectorOffsets[r];
    const last = upperBound(data.sectorTime, t, lo, data.sectorOffsets[r + 1]) - 1;
    return last < lo ? NaN : data.sectorBearing[last];
  }

  function deliveredBy(t) {
    return upperBound(data.deliveryTimes, t);
  }

  // ------------------------------------------------------------------------------- view
  function worldToScreen(x, y) {
    return [view.width / 2 + (x - view.x) * view.scale, view.height / 2 - (y - view.y) * view.scale];
  }

  function screenToWorld(px, py) {
    return [view.x + (px - view.width / 2) / view.scale, view.y - (py - view.height / 2) / view.scale];
  }

  function fitScale() {
    return Math.max(1e-3, Math.min(view.width - 40, view.height - 40) / meta.arenaSize);
  }

  function fitView() {
    view.x = 0;
    view.y = 0;
    view.scale = fitScale();
    viewChanged();
  }

  function viewChanged() {
    sceneStale = true;
    needsDraw = true;
  }

  function resize() {
    const box = canvas.getBoundingClientRect();
    const fitted = Math.abs(view.scale - fitScale()) < 1e-9 && view.x === 0 && view.y === 0;
    view.width = Math.max(1, box.width);
    view.height = Math.max(1, box.height);
    view.dpr = window.devicePixelRatio || 1;
    for (const c of [canvas, sceneLayer]) {
      c.width = Math.round(view.width * view.dpr);
      c.height = Math.round(view.height * view.dpr);
    }
    if (fitted || state.frames === 0) view.scale = fitScale();
    drawCurveLayer();
    viewChanged();
  }

  function niceStep(minimum) {
    const power = 10 ** Math.floor(Math.log10(minimum));
    for (const factor of [1, 2, 5, 10]) if (factor * power >= minimum) return factor * power;
    return 10 * power;
  }

  // --------------------------------------------------------------------------- drawing
  function withAlpha(c, alpha, paint) {
    c.globalAlpha = alpha;
    paint();
    c.globalAlpha = 1;
  }

  function squarePath(c, halfWidth) {
    const [x0, y0] = worldToScreen(-halfWidth, halfWidth);
    const side = 2 * halfWidth * view.scale;
    c.rect(x0, y0, side, side);
  }

  function drawScene() {
    const c = sceneLayer.getContext("2d");
    c.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
    if (!sceneStale) {
      if (state.layers.targets) paintChangedTargets(c);
      data.pending.length = 0;
      return;
    }
    c.fillStyle = style.page;
    c.fillRect(0, 0, view.width, view.height);
    c.beginPath();
    squarePath(c, HALF);
    c.fillStyle = style.floor;
    c.fill();
    if (state.layers.grid) drawGrid(c);
    if (state.layers.regions && meta.regions) drawRegions(c);
    if (state.layers.plan) drawPlan(c);
    if (state.layers.targets) drawTargets(c);
    data.pending.length = 0;
    c.beginPath();
    squarePath(c, meta.nestSize / 2);
    c.fillStyle = style.nestFill;
    c.fill();
    c.lineWidth = 2;
    c.strokeStyle = style.nestEdge;
    c.stroke();
    c.beginPath();
    squarePath(c, HALF);
    c.lineWidth = Math.max(2, 0.05 * view.scale);
    c.strokeStyle = style.wall;
    c.stroke();
    sceneStale = false;
  }

  function drawGrid(c) {
    const step = niceStep(40 / view.scale);
    const [left, top] = screenToWorld(0, 0);
    const [right, bottom] = screenToWorld(view.width, view.height);
    c.beginPath();
    for (let v = Math.ceil(Math.max(-HALF, left) / step) * step; v <= Math.min(HALF, right); v += step) {
      const [px] = worldToScreen(v, 0);
      c.moveTo(Math.round(px) + 0.5, worldToScreen(0, HALF)[1]);
      c.lineTo(Math.round(px) + 0.5, worldToScreen(0, -HALF)[1]);
    }
    for (let v = Math.ceil(Math.max(-HALF, bottom) / step) * step; v <= Math.min(HALF, top); v += step) {
      const [, py] = worldToScreen(0, v);
      c.moveTo(worldToScreen(-HALF, 0)[0], Math.round(py) + 0.5);
      c.lineTo(worldToScreen(HALF, 0)[0], Math.round(py) + 0.5);
    }
    c.lineWidth = 1;
    c.strokeStyle = style.grid;
    c.stroke();
  }

  function robotColour(r) {
    return style.robotColours[r % style.robotColours.length];
  }

  function drawRegions(c) {
    meta.regions.forEach(([outer, inner], r) => {
      c.beginPath();
      squarePath(c, outer);
      if (inner > 0) squarePath(c, inner);
      c.fillStyle = robotColour(r);
      withAlpha(c, 0.07, () => c.fill("evenodd"));
      c.beginPath();
      squarePath(c, outer);
      c.setLineDash([6, 4]);
      c.lineWidth = 1;
      c.strokeStyle = robotColour(r);
      withAlpha(c, 0.55, () => c.stroke());
      c.setLineDash([]);
    });
  }

  function drawPlan(c) {
    const { planX, planY, planOffsets } = data;
    c.lineWidth = 1;
    for (let r = 0; r < N; r++) {
      c.beginPath();
      for (let i = planOffsets[r]; i < planOffsets[r + 1]; i++) {
        const [px, py] = worldToScreen(planX[i], planY[i]);
        if (i === planOffsets[r]) c.moveTo(px, py); else c.lineTo(px, py);
      }
      c.strokeStyle = robotColour(r);
      withAlpha(c, 0.3, () => c.stroke());
    }
  }

  function targetSide() {
    return Math.max(style.minTargetSizePx, style.targetSizeM * view.scale);
  }

  function drawTargets(c) {
    const side = targetSide();
    const { targetX, targetY, targetState } = data;
    const paths = style.targetStateColours.map(() => new Path2D());
    for (let i = 0; i < M; i++) {
      const [px, py] = worldToScreen(targetX[i], targetY[i]);
      if (px < -side || py < -side || px > view.width + side || py > view.height + side) continue;
      paths[targetState[i]].rect(px - side / 2, py - side / 2, side, side);
    }
    for (const s of TARGET_DRAW_ORDER) {
      c.fillStyle = style.targetStateColours[s];
      c.fill(paths[s]);
    }
  }

  function paintChangedTargets(c) {
    const side = targetSide();
    for (const i of data.pending) {  // target colours are opaque: painting over replaces the old state
      const [px, py] = worldToScreen(data.targetX[i], data.targetY[i]);
      c.fillStyle = style.targetStateColours[data.targetState[i]];
      c.fillRect(px - side / 2, py - side / 2, side, side);
    }
  }

  function robotRadius() {
    return Math.max(style.minRobotRadiusPx, meta.robotRadius * view.scale);
  }

  function screenPoses() {
    const xs = new Float32Array(N);
    const ys = new Float32Array(N);
    for (let r = 0; r < N; r++) [xs[r], ys[r]] = worldToScreen(data.pose.x[r], data.pose.y[r]);
    return [xs, ys];
  }

  function drawSectors(c) {
    const [cx, cy] = worldToScreen(0, 0);
    const reach = meta.arenaSize * view.scale;
    const half = meta.sectorHalfAngle;
    c.save();
    c.beginPath();
    squarePath(c, HALF);
    c.clip();
    for (let r = 0; r < N; r++) {
      const bearing = sectorBearing(r, state.time);
      if (Number.isNaN(bearing)) continue;
      c.beginPath();
      c.moveTo(cx, cy);
      c.arc(cx, cy, reach, -(bearing + half), -(bearing - half));
      c.closePath();
      c.fillStyle = robotColour(r);
      c.strokeStyle = robotColour(r);
      c.lineWidth = 1;
      withAlpha(c, 0.14, () => c.fill());
      withAlpha(c, 0.6, () => c.stroke());
    }
    c.restore();
  }

  function drawTrails(c) {
    const t = state.time;
    const since = Math.max(data.times[0], t - state.trailSeconds);
    const span = (t - since) / TRAIL_BUCKETS;
    if (!(span > 0)) return;
    const { x, y, pose } = data;
    const colours = style.robotColours.length;
    c.lineWidth = N <= 50 ? 1.6 : 1;  // a software rasteriser strokes 1-pixel lines far faster
    c.lineJoin = "round";
    for (let b = 0; b < TRAIL_BUCKETS; b++) {
      const first = sampleIndex(t - (b + 1) * span);
      const last = Math.min(pose.sample, sampleIndex(t - b * span) + 1);  // overlaps the next bucket
      for (let colour = 0; colour < Math.min(colours, N); colour++) {
        c.beginPath();
        for (let r = colour; r < N; r += colours) {
          let [px, py] = worldToScreen(x[first * N + r], y[first * N + r]);
          c.moveTo(px, py);
          for (let k = first + 1; k <= last; k++) {
            [px, py] = worldToScreen(x[k * N + r], y[k * N + r]);
            c.lineTo(px, py);
          }
          if (b === 0) c.lineTo(...worldToScreen(pose.x[r], pose.y[r]));
        }
        c.strokeStyle = style.robotColours[colour];
        withAlpha(c, 0.85 * (1 - b / TRAIL_BUCKETS), () => c.stroke());
      }
    }
  }

  function drawCameras(c, xs, ys) {
    const { near, far, nearHalfWidth, farHalfWidth } = meta.camera;
    const corners = [[near, nearHalfWidth], [far, farHalfWidth], [far, -farHalfWidth], [near, -nearHalfWidth]];
    c.beginPath();
    for (let r = 0; r < N; r++) {
      const cos = Math.cos(data.pose.theta[r]);
      const sin = Math.sin(data.pose.theta[r]);
      corners.forEach(([ahead, left], i) => {
        const px = xs[r] + (ahead * cos - left * sin) * view.scale;
        const py = ys[r] - (ahead * sin + left * cos) * view.scale;
        if (i === 0) c.moveTo(px, py); else c.lineTo(px, py);
      });
      c.closePath();
    }
    c.fillStyle = "#ffffff";
    withAlpha(c, 0.08, () => c.fill());
    c.strokeStyle = "#ffffff";
    c.lineWidth = 1;
    withAlpha(c, 0.3, () => c.stroke());
  }

  function colourGroup(r) {
    if (state.colourKey === "mode") return [style.modeColours, robotCode(data.mode, r)];
    if (state.colourKey === "role") return [style.roleColours, robotCode(data.role, r)];
    return [style.robotColours, r];
  }

  function drawRobots(c, xs, ys) {
    const radius = robotRadius();
    const palette = colourGroup(0)[0];
    const group = new Uint8Array(N);
    for (let r = 0; r < N; r++) group[r] = colourGroup(r)[1] % palette.length;
    const discs = (members, extra) => {
      c.beginPath();
      for (const r of members) {
        c.moveTo(xs[r] + radius + extra, ys[r]);
        c.arc(xs[r], ys[r], radius + extra, 0, TAU);
      }
    };
    const byKey = (keyOf, count) => {
      const lists = Array.from({ length: count }, () => []);
      for (let r = 0; r < N; r++) lists[keyOf(r)].push(r);
      return lists;
    };
    byKey((r) => group[r], palette.length).forEach((members, g) => {
      if (!members.length) return;
      discs(members, 0);
      c.fillStyle = palette[g];
      c.fill();
    });
    if (state.colourKey !== "role") {
      const ring = Math.max(1, radius * 0.22);
      c.lineWidth = ring;
      byKey((r) => robotCode(data.role, r) % style.roleColours.length, style.roleColours.length)
        .forEach((members, role) => {
          if (!members.length) return;
          discs(members, ring / 2);
          c.strokeStyle = style.roleColours[role];
          c.stroke();
        });
    }
    c.beginPath();
    for (let r = 0; r < N; r++) {
      c.moveTo(xs[r], ys[r]);
      c.lineTo(xs[r] + radius * Math.cos(data.pose.theta[r]), ys[r] - radius * Math.sin(data.pose.theta[r]));
    }
    c.lineWidth = Math.max(1, radius * 0.3);
    c.lineCap = "round";
    c.strokeStyle = style.heading;
    c.stroke();
    drawCarried(c, xs, ys, radius);
  }

  function drawCarried(c, xs, ys, radius) {
    const side = Math.max(3, Math.min(radius, style.targetSizeM * 1.4 * view.scale));
    const reach = Math.max(meta.gripperOffset * view.scale, radius * 0.8);
    c.beginPath();
    for (let r = 0; r < N; r++) {
      if (!robotCode(data.carried, r)) continue;
      const gx = xs[r] + reach * Math.cos(data.pose.theta[r]);
      const gy = ys[r] - reach * Math.sin(data.pose.theta[r]);
      c.rect(gx - side / 2, gy - side / 2, side, side);
    }
    c.fillStyle = style.targetStateColours[CARRIED];
    c.fill();
    c.lineWidth = 1;
    c.strokeStyle = style.heading;
    c.stroke();
  }

  function drawLabels(c, xs, ys) {
    const radius = robotRadius();
    c.font = "600 11px system-ui, sans-serif";
    c.textBaseline = "bottom";
    c.lineWidth = 3;
    c.strokeStyle = style.page;
    for (let r = 0; r < N; r++) {
      const text = String(r + 1);
      c.strokeText(text, xs[r] + radius + 2, ys[r] - radius);
      c.fillStyle = state.colourKey === "robot" ? robotColour(r) : style.text;
      c.fillText(text, xs[r] + radius + 2, ys[r] - radius);
    }
  }

  function drawFollowed(c, xs, ys) {
    const r = state.followed;
    const radius = robotRadius() + 6;
    c.beginPath();
    c.arc(xs[r], ys[r], radius, 0, TAU);
    c.setLineDash([4, 3]);
    c.lineWidth = 2;
    c.strokeStyle = style.text;
    c.stroke();
    c.setLineDash([]);
    const label = `${r + 1} · ${meta.modeNames[robotCode(data.mode, r)] ?? "?"}`;
    c.font = "600 12px system-ui, sans-serif";
    c.textBaseline = "top";
    c.lineWidth = 3;
    c.strokeStyle = style.page;
    c.strokeText(label, xs[r] + radius, ys[r] + radius - 4);
    c.fillStyle = style.text;
    c.fillText(label, xs[r] + radius, ys[r] + radius - 4);
  }

  function drawScaleBar(c) {
    const metres = niceStep(80 / view.scale);
    const length = metres * view.scale;
    const x0 = 16;
    const y0 = view.height - 16;
    c.beginPath();
    c.moveTo(x0, y0 - 5);
    c.lineTo(x0, y0);
    c.lineTo(x0 + length, y0);
    c.lineTo(x0 + length, y0 - 5);
    c.lineWidth = 2;
    c.strokeStyle = style.text;
    c.stroke();
    c.font = "12px system-ui, sans-serif";
    c.textBaseline = "bottom";
    c.fillStyle = style.text;
    c.fillText(`${metres >= 1 ? metres : metres.toFixed(2)} m`, x0 + 4, y0 - 6);
  }

  function draw() {
    updatePoses(state.time);
    if (state.followed >= 0) {
      if (view.x !== data.pose.x[state.followed] || view.y !== data.pose.y[state.followed]) {
        view.x = data.pose.x[state.followed];
        view.y = data.pose.y[state.followed];
        viewChanged();
      }
    }
    syncTargets(state.time);
    if (sceneStale || data.pending.length) drawScene();
    const c = context;
    c.setTransform(1, 0, 0, 1, 0, 0);
    c.drawImage(sceneLayer, 0, 0);
    c.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
    const [xs, ys] = screenPoses();
    if (state.layers.sectors && meta.hasSectors) drawSectors(c);
    if (state.layers.trails) drawTrails(c);
    if (state.layers.camera) drawCameras(c, xs, ys);
    if (state.layers.robots) drawRobots(c, xs, ys);
    if (state.layers.labels) drawLabels(c, xs, ys);
    if (state.followed >= 0) drawFollowed(c, xs, ys);
    drawScaleBar(c);
    updateHud();
    needsDraw = false;
  }

  // ----------------------------------------------------------------------- panel, HUD
  function clockText(seconds) {
    const whole = Math.floor(seconds);
    const h = Math.floor(whole / 3600);
    const m = Math.floor((whole % 3600) / 60);
    const s = String(whole % 60).padStart(2, "0");
    return h ? `${h}:${String(m).padStart(2, "0")}:${s}` : `${String(m).padStart(2, "0")}:${s}`;
  }

  function setText(id, text) {
    const element = $(id);
    if (element.textContent !== text) element.textContent = text;
  }

  function updateHud() {
    const t = state.time;
    const delivered = deliveredBy(t);
    setText("clock", clockText(t));
    setText("clock-seconds", `t = ${t.toFixed(1)} s of ${meta.endTime.toFixed(0)} s`);
    setText("delivered-count", `delivered ${delivered} / ${M}  (${M ? ((100 * delivered) / M).toFixed(1) : "0.0"} %)`);
    setText("speed-note", state.playing ? `playing at ${state.speed}x` : "paused");
    const button = $("play");
    const icon = state.playing ? "pause" : "play";
    if (button.dataset.icon !== icon) {
      button.dataset.icon = icon;
      button.innerHTML = ICONS[icon];
    }
    const scrub = $("scrub");
    if (document.activeElement !== scrub || state.playing) scrub.value = String(t);
    drawCurve();
    const now = performance.now();
    if (now - lastPanelUpdateMs > 150 || !state.playing) {
      lastPanelUpdateMs = now;
      updateRobotInfo();
    }
  }

  function drawCurveLayer() {
    const box = $("curve").getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    curveLayer.width = $("curve").width = Math.max(1, Math.round(box.width * dpr));
    curveLayer.height = $("curve").height = Math.max(1, Math.round(box.height * dpr));
    if (!data) return;
    const c = curveLayer.getContext("2d");
    const w = curveLayer.width;
    const h = curveLayer.height;
    c.clearRect(0, 0, w, h);
    c.beginPath();
    c.moveTo(0, h);
    for (let px = 0; px <= w; px++) {
      const count = deliveredBy((px / w) * meta.endTime);
      c.lineTo(px, h - (M ? (count / M) * (h - 2) : 0));
    }
    c.lineTo(w, h);
    c.closePath();
    c.fillStyle = style.targetStateColours[DELIVERED];
    withAlpha(c, 0.5, () => c.fill());
  }

  function drawCurve() {
    const target = $("curve");
    const c = target.getContext("2d");
    c.clearRect(0, 0, target.width, target.height);
    c.drawImage(curveLayer, 0, 0);
    const px = Math.round((state.time / Math.max(meta.endTime, 1e-9)) * target.width);
    c.fillStyle = style.text;
    c.fillRect(px - 1, 0, 2, target.height);
  }

  function row(name, value) {
    return `<tr><td>${name}</td><td>${value}</td></tr>`;
  }

  function followedDistance(r) {
    if (!data.distance || data.distance.robot !== r) {
      const cumulative = new Float64Array(K);
      for (let k = 1; k < K; k++) {
        cumulative[k] = cumulative[k - 1] + Math.hypot(
          data.x[k * N + r] - data.x[(k - 1) * N + r], data.y[k * N + r] - data.y[(k - 1) * N + r]);
      }
      data.distance = { robot: r, cumulative };
    }
    const k = data.pose.sample;
    return data.distance.cumulative[k] + Math.hypot(
      data.pose.x[r] - data.x[k * N + r], data.pose.y[r] - data.y[k * N + r]);
  }

  function updateRobotInfo() {
    const r = state.followed;
    const box = $("robot-info");
    if (r < 0) {
      if (!box.querySelector(".hint")) box.innerHTML = '<p class="hint">Click a robot to follow it.</p>';
      return;
    }
    let pickedUp = 0;
    let delivered = 0;
    for (let e = 0; e < data.appliedEvents; e++) {
      if (data.eventRobot[e] !== r) continue;
      if (data.eventState[e] === CARRIED) pickedUp++;
      else if (data.eventState[e] === DELIVERED) delivered++;
    }
    const heading = ((data.pose.theta[r] * 180) / Math.PI + 360) % 360;
    const html = `<div class="legend-row"><span class="swatch disc" style="background:${robotColour(r)}"></span>`
      + `<strong>robot ${r + 1}</strong></div><table>`
      + row("role", meta.roleNames[robotCode(data.role, r)] ?? "?")
      + row("mode", meta.modeNames[robotCode(data.mode, r)] ?? "?")
      + row("position", `(${data.pose.x[r].toFixed(2)}, ${data.pose.y[r].toFixed(2)}) m`)
      + row("heading", `${heading.toFixed(0)}°`)
      + row("carrying", String(robotCode(data.carried, r)))
      + row("picked up so far", String(pickedUp))
      + row("delivered so far", String(delivered))
      + row("distance so far", `${followedDistance(r).toFixed(1)} m`)
      + row("distance, whole run", `${meta.distanceByRobot[r].toFixed(1)} m`)
      + '</table><p><button id="unfollow">stop following</button></p>';
    if (box.dataset.html !== html) {
      box.innerHTML = html;
      box.dataset.html = html;
      $("unfollow").addEventListener("click", () => follow(-1));
    }
  }

  function legendRow(swatchClass, colour, label) {
    const property = swatchClass.includes("ring") ? "border-color" : "background";
    return `<div class="legend-row"><span class="swatch ${swatchClass}" style="${property}:${colour}"></span>${label}</div>`;
  }

  function buildLegend() {
    const parts = ['<div class="legend-group">targets (drawn where they were found)</div>'];
    meta.stateNames.forEach((name, s) => parts.push(legendRow("", style.targetStateColours[s],
      s === CARRIED ? "carried (also on its robot)" : name)));
    const roleName = (role) => meta.roleNames[role];
    if (state.colourKey === "robot") {
      parts.push('<div class="legend-group">robots (fill: robot; colours repeat every 10)</div>');
      for (let r = 0; r < Math.min(N, style.robotColours.length); r++) {
        parts.push(legendRow("disc", robotColour(r), `robot ${r + 1}`));
      }
    } else if (state.colourKey === "mode") {
      parts.push('<div class="legend-group">robots (fill: mode)</div>');
      meta.modeNames.forEach((name, m) => parts.push(legendRow("disc", style.modeColours[m % style.modeColours.length], name)));
    } else {
      parts.push('<div class="legend-group">robots (fill: role)</div>');
      data.rolesPresent.forEach((role) => parts.push(legendRow("disc", style.roleColours[role], roleName(role))));
    }
    if (state.colourKey !== "role") {
      parts.push('<div class="legend-group">ring: role</div>');
      data.rolesPresent.forEach((role) => parts.push(legendRow("ring", style.roleColours[role], roleName(role))));
    }
    parts.push('<div class="legend-group">arena</div>');
    parts.push(legendRow("", style.nestEdge, "home nest"));
    parts.push(legendRow("line", robotColour(0), "trail (fades with age), search plan (faint)"));
    if (meta.regions) parts.push(legendRow("", robotColour(0) + "55", "search region of a robot"));
    if (meta.hasSectors) parts.push(legendRow("wedge", robotColour(0), "sector claimed by a robot"));
    $("legend").innerHTML = parts.join("");
  }

  function buildControls() {
    $("title").textContent = meta.title;
    $("subtitle").textContent = meta.subtitle;
    $("speed").innerHTML = SPEEDS.map((s) => `<option value="${s}">${s}x</option>`).join("");
    $("speed").value = String(state.speed);
    $("speed").addEventListener("change", (event) => setSpeed(Number(event.target.value)));
    $("trail-length").innerHTML = TRAIL_CHOICES.map(([s, label]) => `<option value="${s}">${label}</option>`).join("");
    $("trail-length").value = String(state.trailSeconds);
    $("trail-length").addEventListener("change", (event) => {
      state.trailSeconds = Number(event.target.value);
      needsDraw = true;
    });
    $("colour-key").value = state.colourKey;
    $("colour-key").addEventListener("change", (event) => {
      state.colourKey = event.target.value;
      buildLegend();
      needsDraw = true;
    });
    $("layers").innerHTML = LAYERS.filter((layer) => layer[3] !== false)
      .map(([key, label]) => `<label><input type="checkbox" data-layer="${key}">${label}</label>`).join("");
    for (const [key, , visible] of LAYERS) state.layers[key] = visible;
    for (const box of document.querySelectorAll("[data-layer]")) {
      box.checked = state.layers[box.dataset.layer];
      box.addEventListener("change", () => setLayer(box.dataset.layer, box.checked));
    }
    $("play").addEventListener("click", () => (state.playing ? pause() : play()));
    $("step-back").addEventListener("click", (event) => step(-1, event.shiftKey));
    $("step-forward").addEventListener("click", (event) => step(1, event.shiftKey));
    const scrub = $("scrub");
    scrub.max = String(meta.endTime);
    scrub.step = "any";
    scrub.addEventListener("input", () => setTime(Number(scrub.value)));
    setText("time-end", clockText(meta.endTime));
    buildLegend();
  }

  // -------------------------------------------------------------------------- control
  function setTime(t) {
    state.time = Math.min(meta.endTime, Math.max(0, Number(t) || 0));
    needsDraw = true;
  }

  function play() {
    if (state.time >= meta.endTime) state.time = 0;
    state.playing = true;
    lastFrameMs = null;
    needsDraw = true;
  }

  function pause() {
    state.playing = false;
    needsDraw = true;
  }

  function setSpeed(speed) {
    state.speed = Math.max(SPEEDS[0], Math.min(SPEEDS[SPEEDS.length - 1], Number(speed) || 1));
    $("speed").value = String(state.speed);
    needsDraw = true;
  }

  function step(direction, large) {
    pause();
    if (large) {
      setTime(state.time + 10 * direction);
      return;
    }
    const k = sampleIndex(state.time);
    if (direction > 0) setTime(data.times[Math.min(K - 1, k + 1)]);
    else setTime(data.times[data.times[k] < state.time - 1e-6 ? k : Math.max(0, k - 1)]);
  }

  function setLayer(key, visible) {
    if (!(key in state.layers)) throw new Error(`unknown layer ${key}`);
    state.layers[key] = Boolean(visible);
    const box = document.querySelector(`[data-layer="${key}"]`);
    if (box) box.checked = state.layers[key];
    if (["grid", "plan", "regions", "targets"].includes(key)) sceneStale = true;
    needsDraw = true;
  }

  function follow(r) {
    state.followed = r >= 0 && r < N ? r : -1;
    needsDraw = true;
  }

  function robotAt(px, py) {
    const limit = Math.max(robotRadius(), 8);
    let best = -1;
    let bestDistance = limit;
    const [xs, ys] = screenPoses();
    for (let r = 0; r < N; r++) {
      const distance = Math.hypot(xs[r] - px, ys[r] - py);
      if (distance <= bestDistance) {
        best = r;
        bestDistance = distance;
      }
    }
    return best;
  }

  function bindInput() {
    let drag = null;
    canvas.addEventListener("pointerdown", (event) => {
      drag = { x: event.offsetX, y: event.offsetY, moved: false };
      canvas.setPointerCapture(event.pointerId);
    });
    canvas.addEventListener("pointermove", (event) => {
      if (!drag) return;
      const dx = event.offsetX - drag.x;
      const dy = event.offsetY - drag.y;
      if (!drag.moved && Math.hypot(dx, dy) < 4) return;
      drag.moved = true;
      canvas.classList.add("dragging");
      follow(-1);
      view.x -= dx / view.scale;
      view.y += dy / view.scale;
      drag.x = event.offsetX;
      drag.y = event.offsetY;
      viewChanged();
    });
    canvas.addEventListener("pointerup", (event) => {
      if (drag && !drag.moved) follow(robotAt(event.offsetX, event.offsetY));
      drag = null;
      canvas.classList.remove("dragging");
    });
    canvas.addEventListener("wheel", (event) => {
      event.preventDefault();
      const [wx, wy] = screenToWorld(event.offsetX, event.offsetY);
      const fit = fitScale();
      view.scale = Math.min(fit * 400, Math.max(fit * 0.5, view.scale * Math.exp(-event.deltaY * 0.0015)));
      if (state.followed < 0) {  // keep the point under the cursor in place
        view.x = wx - (event.offsetX - view.width / 2) / view.scale;
        view.y = wy + (event.offsetY - view.height / 2) / view.scale;
      }
      viewChanged();
    }, { passive: false });
    canvas.addEventListener("dblclick", () => {
      follow(-1);
      fitView();
    });
    window.addEventListener("keydown", (event) => {
      if (event.target instanceof HTMLSelectElement) return;
      const index = SPEEDS.indexOf(state.speed);
      const actions = {
        " ": () => (state.playing ? pause() : play()),
        ArrowLeft: () => step(-1, event.shiftKey),
        ArrowRight: () => step(1, event.shiftKey),
        "+": () => setSpeed(SPEEDS[Math.min(SPEEDS.length - 1, index + 1)]),
        "-": () => setSpeed(SPEEDS[Math.max(0, index - 1)]),
        Escape: () => follow(-1),
      };
      if (actions[event.key]) {
        event.preventDefault();
        actions[event.key]();
      }
    });
    window.addEventListener("resize", resize);
  }

  function frame(now) {
    state.frames++;
    if (state.playing) {
      const elapsed = lastFrameMs === null ? 0 : Math.min(0.25, (now - lastFrameMs) / 1000);
      state.time = Math.min(meta.endTime, state.time + elapsed * state.speed);
      if (state.time >= meta.endTime) state.playing = false;
      needsDraw = true;
    }
    lastFrameMs = now;
    if (needsDraw) draw();
    if (state.firstFrameMs === null) {
      state.firstFrameMs = performance.now();
      resolveReady();
    }
    requestAnimationFrame(frame);
  }

  // ------------------------------------------------------------------ the test hook
  window.forageReplay = {
    ready,
    meta,
    time: () => state.time,
    duration: () => meta.endTime,
    setTime: (t) => { setTime(t); draw(); },
    play,
    pause,
    playing: () => state.playing,
    setSpeed,
    speed: () => state.speed,
    frameCount: () => state.frames,
    firstFrameMs: () => state.firstFrameMs,
    robotCount: () => N,
    robotWorld: (id) => {
      updatePoses(state.time);
      const r = id - 1;
      return {
        x: data.pose.x[r], y: data.pose.y[r], theta: data.pose.theta[r],
        mode: meta.modeNames[robotCode(data.mode, r)], role: meta.roleNames[robotCode(data.role, r)],
        carried: robotCode(data.carried, r),
      };
    },
    robotScreen: (id) => {  // CSS pixels in the page
      updatePoses(state.time);
      const [px, py] = worldToScreen(data.pose.x[id - 1], data.pose.y[id - 1]);
      const box = canvas.getBoundingClientRect();
      return { x: box.left + px, y: box.top + py };
    },
    worldToScreen: (x, y) => {
      const [px, py] = worldToScreen(x, y);
      const box = canvas.getBoundingClientRect();
      return { x: box.left + px, y: box.top + py };
    },
    layers: () => ({ ...state.layers }),
    setLayer: (key, visible) => { setLayer(key, visible); draw(); },
    follow: (id) => { follow(id - 1); draw(); },
    followed: () => state.followed + 1,
    delivered: () => deliveredBy(state.time),
    targetStates: () => { syncTargets(state.time); return Array.from(data.targetState, (s) => meta.stateNames[s]); },
    activeSectors: () => Array.from({ length: N }, (_, r) => sectorBearing(r, state.time)),
    setColourKey: (key) => { $("colour-key").value = key; state.colourKey = key; buildLegend(); draw(); },
  };

  load().then((decoded) => {
    data = decoded;
    buildControls();
    bindInput();
    resize();
    fitView();
    requestAnimationFrame(frame);
  }).catch((error) => {
    const box = $("message");
    box.hidden = false;
    box.textContent = `Cannot show this replay: ${error.message}`;
    console.error(error);
  });
})();

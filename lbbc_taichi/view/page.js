"use strict";
// lbbc view: one page for a field, a plan, a team or a lifelong run (no server, no network).
// The data is the JSON in #lbbc-data; its large arrays are zlib and base64 (page_data in
// lbbc_taichi/view). window.lbbc is the page's contract with users' scripts and the tests.
(function () {
  const D = JSON.parse(document.getElementById("lbbc-data").textContent);
  const $ = (id) => document.getElementById(id);
  const [H, W] = D.shape;
  const api = window.lbbc = {
    ready: false, kind: D.kind, shape: [H, W], steps: 0, step: 0, playing: false, frames: 0,
    selected: null, hover: null, error: null,
  };
  window.addEventListener("error", (e) => { api.error = String(e.message || e); });

  const COLOURS = { free: [255, 255, 255], wall: [58, 58, 58], goal: [44, 160, 44],
                    margin: [184, 184, 184] };
  const ROBOT = "#1f5fd0", HOME = "#2ca02c", PICKED = "#e011a8";

  async function inflate(b64) {
    const text = atob(b64);
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }

  // -- the map and the field, as two images of W x H pixels -------------------------------
  function image(cells, paint) {
    const c = document.createElement("canvas");
    c.width = W; c.height = H;
    const g = c.getContext("2d");
    const img = g.createImageData(W, H);
    const px = img.data;
    for (let k = 0; k < H * W; k++) {
      const rgb = paint(k, cells[k]);
      px[4 * k] = rgb[0]; px[4 * k + 1] = rgb[1]; px[4 * k + 2] = rgb[2]; px[4 * k + 3] = 255;
    }
    g.putImageData(img, 0, 0);
    return c;
  }
  const KIND = [COLOURS.free, COLOURS.wall, COLOURS.goal, COLOURS.margin];

  function lut(hex) {
    const out = [];
    for (let i = 0; i < hex.length; i += 6) {
      out.push([0, 2, 4].map((j) => parseInt(hex.substr(i + j, 2), 16)));
    }
    return out;
  }

  // -- state --------------------------------------------------------------------------------
  let cells, field = null, colours = null, mapImage, fieldImage = null;
  let n = 0, T = 0, P = null;                   // P: (T+1) x n x 2 cells, Int16
  const view = { s: 1, ox: 0, oy: 0 };          // CSS pixels a cell; cell (0, 0)'s corner
  let pos = new Float64Array(0);                // the robots now, interpolated
  let showField = true, speed = 10, drawQueued = false, shownStep = -1;
  const layerShown = [];
  const canvas = $("lbbc-canvas"), ctx = canvas.getContext("2d");

  function decodeFleet(raw) {
    const delta = new Int16Array(raw.buffer, raw.byteOffset, raw.byteLength / 2);
    const [steps, robots] = D.fleet.paths.shape;
    const out = new Int16Array(delta.length);
    const row = robots * 2;
    for (let k = 0; k < row; k++) out[k] = delta[k];
    for (let t = 1; t < steps; t++) {
      const a = t * row, b = a - row;
      for (let k = 0; k < row; k++) out[a + k] = out[b + k] + delta[a + k];
    }
    return out;
  }

  function at(t) {                              // pos <- every robot at step t (a number)
    const t0 = Math.floor(t), f = t - t0, t1 = Math.min(t0 + 1, T);
    const a = t0 * n * 2, b = t1 * n * 2;
    for (let k = 0; k < 2 * n; k++) pos[k] = f === 0 ? P[a + k] : P[a + k] + f * (P[b + k] - P[a + k]);
  }

  function goalOf(i, t) {                       // [row, col] of robot i's goal at step t, or null
    for (const [t0, t1, r, c] of D.fleet.goals[i]) {
      if (t0 <= t && (t1 < 0 || t <= t1)) return r < 0 ? null : [r, c];
    }
    return null;
  }

  // -- drawing ------------------------------------------------------------------------------
  function openBox() {                          // [r0, c0, r1, c1]: the cells not wall, and a margin
    let r0 = H, c0 = W, r1 = -1, c1 = -1;
    for (let r = 0; r < H; r++) {
      for (let c = 0; c < W; c++) {
        const k = cells[r * W + c];
        if (k === 0 || k === 2) { r0 = Math.min(r0, r); r1 = Math.max(r1, r); c0 = Math.min(c0, c); c1 = Math.max(c1, c); }
      }
    }
    if (r1 < 0) return [0, 0, H, W];
    const m = Math.ceil(0.03 * Math.max(r1 - r0, c1 - c0)) + 1;
    return [Math.max(0, r0 - m), Math.max(0, c0 - m), Math.min(H, r1 + 1 + m), Math.min(W, c1 + 1 + m)];
  }

  function fit() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    const [r0, c0, r1, c1] = openBox();
    view.s = Math.max(1e-3, 0.98 * Math.min(w / (c1 - c0), h / (r1 - r0)));
    view.ox = (w - view.s * (c1 - c0)) / 2 - view.s * c0;
    view.oy = (h - view.s * (r1 - r0)) / 2 - view.s * r0;
  }

  function resize() {
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
    canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
    draw();
  }

  function polyline(points) {
    if (!points.length) return;
    ctx.moveTo(points[0][1] + 0.5, points[0][0] + 0.5);
    for (let k = 1; k < points.length; k++) ctx.lineTo(points[k][1] + 0.5, points[k][0] + 0.5);
  }

  // What does not move with the time (the map, the field, a plan's curves) is drawn into
  // `still` once a zoom: the map's part around the view (one view's size on every side, so a
  // drag moves that image until it runs out); a frame is that image and the robots on it.
  const still = document.createElement("canvas"), stillCtx = still.getContext("2d");
  let stillKey = "", region = null;              // region: CSS pixels of the map's plane
  let zoomedAt = -1e9, settle = 0;
  const SETTLE = 150;                            // ms after the last wheel notch
  const paths2d = [];                            // a plan's curves of each layer, one Path2D

  function covers(r, x0, y0, w, h) {
    return r && x0 >= r.x0 && y0 >= r.y0 && x0 + w <= r.x0 + r.w && y0 + h <= r.y0 + r.h;
  }

  function drawStill(dpr, s) {
    const cw = canvas.width / dpr, ch = canvas.height / dpr;
    const rest = [canvas.width, canvas.height, showField, ...layerShown].join();
    const key = `${rest}|${s}`;
    const vx = -view.ox, vy = -view.oy;          // the view, in the map's plane
    const mapW = W * s, mapH = H * s;
    const need = [Math.max(vx, 0), Math.max(vy, 0)];
    need.push(Math.max(0, Math.min(vx + cw, mapW) - need[0]), Math.max(0, Math.min(vy + ch, mapH) - need[1]));
    if (key === stillKey && covers(region, ...need)) return;
    if (region && performance.now() - zoomedAt < SETTLE && stillKey === `${rest}|${region.s}`) {
      clearTimeout(settle);                      // a zoom under way: the last image, scaled,
      settle = setTimeout(redraw, SETTLE);       // and drawn sharp once the wheel rests
      return;
    }
    const m = key === stillKey ? 1 : 0.1;         // a drag ran out: room for more; a zoom: little
    stillKey = key;
    const x0 = Math.max(0, Math.floor(vx - m * cw)), y0 = Math.max(0, Math.floor(vy - m * ch));
    region = { x0, y0, s, w: Math.max(1, Math.min(mapW, Math.ceil(vx + (1 + m) * cw)) - x0),
               h: Math.max(1, Math.min(mapH, Math.ceil(vy + (1 + m) * ch)) - y0) };
    still.width = Math.ceil(region.w * dpr); still.height = Math.ceil(region.h * dpr);
    const g = stillCtx;
    g.setTransform(dpr * s, 0, 0, dpr * s, -dpr * x0, -dpr * y0);
    g.imageSmoothingEnabled = false;
    g.drawImage(showField && fieldImage ? fieldImage : mapImage, 0, 0);
    D.layers.forEach((layer, k) => {
      if (!layerShown[k]) return;
      if (!paths2d[k]) {
        const p = new Path2D();
        for (const points of layer.robots) {
          if (!points.length) continue;
          p.moveTo(points[0][1] + 0.5, points[0][0] + 0.5);
          for (let j = 1; j < points.length; j++) p.lineTo(points[j][1] + 0.5, points[j][0] + 0.5);
        }
        paths2d[k] = p;
      }
      g.strokeStyle = layer.colour;
      g.lineWidth = 2 / s;
      g.stroke(paths2d[k]);
    });
  }

  function draw() {
    drawQueued = false;
    const dpr = window.devicePixelRatio || 1, s = view.s;
    drawStill(dpr, s);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#f4f4f4";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    const f = s / region.s;                      // 1 but while a zoom is under way
    if (f === 1) ctx.drawImage(still, Math.round(dpr * (region.x0 + view.ox)), Math.round(dpr * (region.y0 + view.oy)));
    else ctx.drawImage(still, dpr * (region.x0 * f + view.ox), dpr * (region.y0 * f + view.oy),
                       still.width * f, still.height * f);
    ctx.setTransform(dpr * s, 0, 0, dpr * s, dpr * view.ox, dpr * view.oy);
    if (n) drawRobots(s);
    api.frames += 1;
  }

  function drawRobots(s) {
    const t = Math.round(api.step), size = Math.max(0.8, 4 / s), h = size / 2;
    const i0 = api.selected;
    if (i0 !== null) {
      const path = [];
      for (let u = 0; u <= T; u++) path.push([P[(u * n + i0) * 2], P[(u * n + i0) * 2 + 1]]);
      ctx.strokeStyle = PICKED;
      ctx.lineWidth = 2.5 / s;
      ctx.beginPath(); polyline(path); ctx.stroke();
      const g = goalOf(i0, t);
      if (g) {
        ctx.lineWidth = 2 / s;
        ctx.beginPath();
        ctx.arc(g[1] + 0.5, g[0] + 0.5, Math.max(0.6, 7 / s), 0, 2 * Math.PI);
        ctx.stroke();
      }
    }
    const paths = [new Path2D(), new Path2D()];        // robots away from, and on, their goals
    for (let i = 0; i < n; i++) {
      const g = goalOf(i, t);
      const on = g !== null && g[0] === pos[2 * i] && g[1] === pos[2 * i + 1];
      paths[on ? 1 : 0].rect(pos[2 * i + 1] + 0.5 - h, pos[2 * i] + 0.5 - h, size, size);
    }
    ctx.fillStyle = ROBOT;
    ctx.fill(paths[0]);
    ctx.fillStyle = HOME;
    ctx.fill(paths[1]);
    if (i0 !== null) {
      ctx.fillStyle = PICKED;
      const e = Math.max(1.2, 7 / s);
      ctx.fillRect(pos[2 * i0 + 1] + 0.5 - e / 2, pos[2 * i0] + 0.5 - e / 2, e, e);
    }
  }

  function redraw() {
    if (!drawQueued) { drawQueued = true; requestAnimationFrame(draw); }
  }

  // -- the colour bar, the legend, the tasks chart, the table -------------------------------
  function number(v) {
    return Math.abs(v) >= 1e4 || (v !== 0 && Math.abs(v) < 1e-3) ? v.toExponential(3) : v.toPrecision(4);
  }

  function colourBar() {
    const bar = $("lbbc-colorbar"), g = bar.getContext("2d");
    for (let x = 0; x < bar.width; x++) {
      const c = colours[Math.min(255, Math.floor(256 * x / bar.width))];
      g.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
      g.fillRect(x, 0, 1, bar.height);
    }
    $("lbbc-colorbar-min").textContent = number(D.field.min);
    $("lbbc-colorbar-max").textContent = number(D.field.max);
    $("lbbc-colorbar-label").textContent = D.field.label;
  }

  function unit() { return D.frame ? "m" : "cells"; }
  function metres(cellsLong) { return D.frame ? cellsLong * D.frame.resolution : cellsLong; }

  function legend() {
    const box = $("lbbc-legend");
    const item = (colour, text, check) => {
      const div = document.createElement("div");
      if (check) div.appendChild(check);
      const sw = document.createElement("span");
      sw.className = "swatch"; sw.style.background = colour;
      div.appendChild(sw);
      div.appendChild(document.createTextNode(text));
      box.appendChild(div);
    };
    const margin = cells.some((v) => v === 3);
    item("rgb(58,58,58)", "wall");
    if (margin) item("rgb(184,184,184)", "the body's margin");
    if (cells.some((v) => v === 2)) item("rgb(44,160,44)", "goal");
    D.layers.forEach((layer, k) => {
      const check = document.createElement("input");
      check.type = "checkbox"; check.checked = true; check.id = `lbbc-layer-${k}`;
      check.addEventListener("change", () => { layerShown[k] = check.checked; redraw(); });
      layerShown[k] = true;
      const ls = layer.lengths.slice().sort((a, b) => a - b);
      const len = ls.length === 1 ? `length ${number(metres(ls[0]))} ${unit()}`
        : `median length ${number(metres(ls[Math.floor(ls.length / 2)]))} ${unit()}`;
      const some = layer.robots.length < ls.length ? ` (drawn for the first ${layer.robots.length})` : "";
      item(layer.colour, `${layer.name}: ${len}${some}`, check);
    });
    if (n) {
      item(ROBOT, "robot");
      item(HOME, "robot on its goal");
      item(PICKED, "selected robot, its path and goal");
    }
  }

  function tasksChart() {
    const c = $("lbbc-tasks"), g = c.getContext("2d");
    const done = D.tasks.done, total = Math.max(1, done.length);
    const x = (t) => 28 + (c.width - 34) * t / Math.max(1, T);
    const y = (k) => c.height - 14 - (c.height - 22) * k / total;
    g.clearRect(0, 0, c.width, c.height);
    g.fillStyle = "#444"; g.font = "10px sans-serif";
    g.fillText(String(done.length), 2, y(total) + 4);
    g.fillText("0", 2, y(0) + 3);
    g.fillText("tasks done", 32, 10);
    g.fillText(`step ${T}`, c.width - 48, c.height - 2);
    g.strokeStyle = "#1f5fd0"; g.lineWidth = 1.5;
    g.beginPath(); g.moveTo(x(0), y(0));
    done.forEach((t, k) => { g.lineTo(x(t), y(k)); g.lineTo(x(t), y(k + 1)); });
    g.lineTo(x(T), y(done.length)); g.stroke();
    g.strokeStyle = PICKED; g.beginPath();
    g.moveTo(x(api.step), 12); g.lineTo(x(api.step), c.height - 14); g.stroke();
  }

  let sortKey = 0, sortDir = 1;
  const TABLE_ROWS = 500;
  function table() {
    const t = D.fleet.table, head = $("lbbc-table").tHead, body = $("lbbc-table").tBodies[0];
    head.innerHTML = "";
    const tr = head.insertRow();
    t.columns.forEach((name, k) => {
      const th = document.createElement("th");
      th.textContent = name + (k === sortKey ? (sortDir > 0 ? " \u25b2" : " \u25bc") : "");
      th.addEventListener("click", () => {
        sortDir = k === sortKey ? -sortDir : 1; sortKey = k; table();
      });
      tr.appendChild(th);
    });
    const rows = t.rows.slice().sort((a, b) => {
      const u = a[sortKey], v = b[sortKey];
      const c = typeof u === "number" && typeof v === "number" ? u - v : String(u).localeCompare(String(v));
      return sortDir * c || a[0] - b[0];
    });
    body.innerHTML = "";
    rows.slice(0, TABLE_ROWS).forEach((row) => {
      const r = body.insertRow();
      r.dataset.robot = row[0];
      if (row[0] === api.selected) r.className = "selected";
      row.forEach((v) => { r.insertCell().textContent = Array.isArray(v) ? `(${v.join(", ")})` : v; });
      r.addEventListener("click", () => select(row[0]));
    });
    $("lbbc-table-note").textContent = rows.length > TABLE_ROWS
      ? `the first ${TABLE_ROWS} of ${rows.length} robots by this order` : "";
  }

  function describe() {
    const i = api.selected, box = $("lbbc-selected");
    if (i === null) { box.textContent = ""; return; }
    const row = D.fleet.table.rows[i], cols = D.fleet.table.columns;
    const g = goalOf(i, Math.round(api.step));
    const here = [pos[2 * i], pos[2 * i + 1]];
    box.textContent = `robot ${i} at (${here.map((v) => +v.toFixed(2)).join(", ")})` +
      (D.frame ? ` = (${toMetres(here[0], here[1]).join(", ")}) m` : "") +
      `\ngoal ${g ? "(" + g.join(", ") + ")" : "none now"}\n` +
      cols.slice(1).map((c, k) => `${c}: ${Array.isArray(row[k + 1]) ? row[k + 1].join(", ") : row[k + 1]}`).join(" \u00b7 ");
  }

  // -- the contract -------------------------------------------------------------------------
  function setStep(t) {
    t = Math.min(T, Math.max(0, Number(t) || 0));
    api.step = t;
    if (n) at(t);
    const whole = Math.floor(t);
    if (whole !== shownStep) {
      shownStep = whole;
      $("lbbc-step").value = String(whole);
      $("lbbc-step-text").textContent = `${whole} / ${T}`;
      if (D.tasks) tasksChart();
    }
    if (api.selected !== null) describe();
    redraw();
    return api.step;
  }

  let last = null;
  function tick(now) {
    if (!api.playing) { last = null; return; }
    if (last !== null) {
      const t = Math.min(T, api.step + (now - last) / 1000 * speed);
      setStep(t);
      if (t >= T) { pause(); return; }
    }
    last = now;
    requestAnimationFrame(tick);
  }

  function play() {
    if (!T || api.playing) return;
    if (api.step >= T) setStep(0);
    api.playing = true;
    $("lbbc-play").textContent = "pause";
    last = null;
    requestAnimationFrame(tick);
  }

  function pause() {
    api.playing = false;
    $("lbbc-play").textContent = "play";
  }

  function select(i) {
    api.selected = i === null || i === undefined || !(i >= 0 && i < n) ? null : Number(i);
    for (const r of $("lbbc-table").tBodies[0].rows) {
      r.className = Number(r.dataset.robot) === api.selected ? "selected" : "";
    }
    describe();
    redraw();
    return api.selected;
  }

  function digits() { return Math.max(0, Math.ceil(-Math.log10(D.frame.resolution / 2))) + 1; }

  function toMetres(row, col) {
    const res = D.frame.resolution, [x0, y0, yaw] = D.frame.origin;
    const u = (col + 0.5) * res, v = (H - 1 - row + 0.5) * res;
    const x = x0 + Math.cos(yaw) * u - Math.sin(yaw) * v;
    const y = y0 + Math.sin(yaw) * u + Math.cos(yaw) * v;
    const d = digits();
    return [Number(x.toFixed(d)), Number(y.toFixed(d))];
  }

  function cellToClient(row, col) {
    const rect = canvas.getBoundingClientRect();
    return { x: rect.left + view.ox + (col + 0.5) * view.s, y: rect.top + view.oy + (row + 0.5) * view.s };
  }

  function cellAt(clientX, clientY) {
    const rect = canvas.getBoundingClientRect();
    return [(clientY - rect.top - view.oy) / view.s - 0.5, (clientX - rect.left - view.ox) / view.s - 0.5];
  }

  function hoverAt(clientX, clientY) {
    const [fr, fc] = cellAt(clientX, clientY);
    const row = Math.round(fr), col = Math.round(fc);
    if (row < 0 || row >= H || col < 0 || col >= W) {
      api.hover = null; $("lbbc-hover").textContent = ""; return;
    }
    const v = field ? field[row * W + col] : NaN;
    const xy = D.frame ? toMetres(row, col) : null;
    api.hover = { row, col, x: xy ? xy[0] : null, y: xy ? xy[1] : null,
                  value: Number.isFinite(v) ? v : null };
    const what = ["free", "wall", "goal", "the body's margin"][cells[row * W + col]];
    $("lbbc-hover").textContent = `row ${row}, col ${col}` + (xy ? ` \u00b7 x ${xy[0]} m, y ${xy[1]} m` : "") +
      ` \u00b7 ${what}` + (field ? ` \u00b7 log w ${Number.isFinite(v) ? number(v) : "-"}` : "");
  }

  function pick(clientX, clientY) {
    if (!n) return null;
    const [r, c] = cellAt(clientX, clientY);
    let best = null, bestD = Math.max(0.75, 8 / view.s) ** 2;
    for (let i = 0; i < n; i++) {
      const d = (pos[2 * i] - r) ** 2 + (pos[2 * i + 1] - c) ** 2;
      if (d <= bestD) { bestD = d; best = i; }
    }
    return best;
  }

  // -- input --------------------------------------------------------------------------------
  function wire() {
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      const rect = canvas.getBoundingClientRect();
      const mx = e.clientX - rect.left, my = e.clientY - rect.top;
      const minS = 0.25 * Math.min(canvas.clientWidth / W, canvas.clientHeight / H);
      const s = Math.min(512, Math.max(minS, view.s * Math.exp(-e.deltaY * 0.002)));
      view.ox = mx - (mx - view.ox) * s / view.s;
      view.oy = my - (my - view.oy) * s / view.s;
      view.s = s;
      zoomedAt = performance.now();
      hoverAt(e.clientX, e.clientY);
      redraw();
    }, { passive: false });
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, ox: view.ox, oy: view.oy, moved: false };
      try { canvas.setPointerCapture(e.pointerId); } catch (_) { /* a script's own event */ }
      canvas.classList.add("dragging");
    });
    canvas.addEventListener("pointermove", (e) => {
      if (drag) {
        const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
        if (dx * dx + dy * dy > 16) drag.moved = true;
        if (drag.moved) { view.ox = drag.ox + dx; view.oy = drag.oy + dy; redraw(); }
      }
      hoverAt(e.clientX, e.clientY);
    });
    canvas.addEventListener("pointerup", (e) => {
      if (drag && !drag.moved) select(pick(e.clientX, e.clientY));
      drag = null;
      canvas.classList.remove("dragging");
    });
    canvas.addEventListener("pointerleave", () => { if (!drag) { api.hover = null; $("lbbc-hover").textContent = ""; } });
    $("lbbc-step").addEventListener("input", (e) => { pause(); setStep(Number(e.target.value)); });
    $("lbbc-play").addEventListener("click", () => (api.playing ? pause() : play()));
    $("lbbc-prev").addEventListener("click", () => { pause(); setStep(Math.ceil(api.step) - 1); });
    $("lbbc-next").addEventListener("click", () => { pause(); setStep(Math.floor(api.step) + 1); });
    $("lbbc-speed").addEventListener("change", (e) => { speed = Number(e.target.value); });
    $("lbbc-fit").addEventListener("click", () => { fit(); redraw(); });
    $("lbbc-field-toggle").addEventListener("change", (e) => { showField = e.target.checked; redraw(); });
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "INPUT" && e.target.type !== "checkbox") return;
      if (e.key === " ") { e.preventDefault(); api.playing ? pause() : play(); }
      else if (e.key === "ArrowRight") { pause(); setStep(Math.floor(api.step) + 1); }
      else if (e.key === "ArrowLeft") { pause(); setStep(Math.ceil(api.step) - 1); }
      else if (e.key === "0") { fit(); redraw(); }
    });
    new ResizeObserver(() => resize()).observe($("lbbc-stage"));
  }

  async function start() {
    cells = await inflate(D.cells);
    mapImage = image(cells, (k, kind) => KIND[kind]);
    if (D.field) {
      field = new Float32Array((await inflate(D.field.data)).buffer);
      colours = lut(D.field.colours);
      const lo = D.field.min, span = D.field.max - D.field.min || 1;
      fieldImage = image(cells, (k, kind) => {
        const v = field[k];
        if ((kind !== 0 && kind !== 2) || !Number.isFinite(v)) return KIND[kind === 2 ? 0 : kind];
        return colours[Math.min(255, Math.max(0, Math.floor(256 * (v - lo) / span)))];
      });
      colourBar();
    }
    if (D.fleet) {
      n = D.fleet.n; T = D.fleet.steps;
      P = decodeFleet(await inflate(D.fleet.paths.data));
      pos = new Float64Array(2 * n);
      $("lbbc-step").max = String(T);
      table();
    }
    api.steps = T;
    $("lbbc-player").hidden = !D.fleet;
    $("lbbc-table-box").hidden = !D.fleet;
    $("lbbc-hint-robots").hidden = !D.fleet;
    $("lbbc-field-toggle-label").hidden = !D.field;
    $("lbbc-colorbar-box").hidden = !D.field;
    $("lbbc-tasks").hidden = !D.tasks;
    legend();
    Object.defineProperty(api, "positions", {
      get() { const out = []; for (let i = 0; i < n; i++) out.push([pos[2 * i], pos[2 * i + 1]]); return out; },
    });
    Object.assign(api, { setStep, play, pause, select, cellToClient });
    wire();
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
    canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
    fit();
    setStep(0);
    draw();
    api.ready = true;
  }

  start().catch((e) => { api.error = String(e && e.stack || e); console.error(e); });
})();

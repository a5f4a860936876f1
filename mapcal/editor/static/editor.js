// mapcal edit: place VLP landmarks and labels on a floor plan and save layout.yaml.
// Plain JS, no build step, nothing from the network. The plan is drawn on one canvas with a
// view transform (screen = image * scale + offset, CSS pixels), so a 10 000 x 8 000 plan pans and
// zooms without per-pixel DOM. Image pixels are (u, v) = (column, row), centres at whole numbers.
"use strict";

(function () {
  const TOKEN = new URLSearchParams(window.location.search).get("token") || "";
  const HIT_RADIUS = 10;          // [CSS px] how close a click must be to pick a mark
  const ARROW_LEN = 30;           // [CSS px] heading arrow of a label
  const HANDLE_LEN = 46;          // [CSS px] heading handle of the selected label
  const CLICK_SLOP = 4;           // [CSS px] a press that moves less is a click
  const MAX_LEVEL_SIDE = 4096;    // [px] plans larger than this get downsampled copies for zoomed-out views
  const UNDO_DEPTH = 200;

  const $ = (id) => document.getElementById(id);
  const canvas = $("plan");
  const ctx = canvas.getContext("2d");

  const state = {
    doc: null,              // the layout (API form, without image_size)
    size: [1, 1],           // plan [width, height], px
    file: "",
    savedJSON: "",          // JSON of the layout as last saved / loaded
    sel: null,              // {kind: "landmarks" | "labels", index}
    mode: "select",         // "select" | "landmark" | "label"
    view: { scale: 1, tx: 0, ty: 0 },
    undo: [], redo: [],
    error: null,            // {message, field} from the server
    saving: false,
    calib: null,            // GET /api/calibration
    levels: [],             // [{img, factor}] the plan at full size and downsampled copies
    cursor: null,           // [u, v] under the mouse
  };

  // ---------------------------------------------------------------- helpers
  function api(path, options) {
    const opts = Object.assign({ headers: {} }, options || {});
    opts.headers["X-Mapcal-Token"] = TOKEN;
    return fetch(path, opts);
  }
  function round3(x) { return Math.round(x * 1000) / 1000; }
  function fmt(x, nd) { return Number.isFinite(x) ? String(round3(Number(x.toFixed(nd)))) : ""; }
  function normId(id) {
    const text = String(id).trim();
    return /^[+-]?\d+(\.0*)?$/.test(text) ? String(parseInt(text, 10)) : text;
  }
  function dirty() { return state.doc !== null && JSON.stringify(state.doc) !== state.savedJSON; }
  function items(kind) { return state.doc ? state.doc[kind] : []; }
  function selected() { return state.sel ? items(state.sel.kind)[state.sel.index] : null; }
  function calibFor(kind, item) {
    if (!state.calib || !item) return null;
    if (kind === "landmarks") {
      const key = normId(item.id);
      return state.calib.landmarks.find((c) => c.id === key) || null;
    }
    const key = normId(item.id).toLowerCase();
    return state.calib.labels.find((c) => String(c.id).toLowerCase() === key) || null;
  }
  function toScreen(u, v) {
    const s = state.view;
    return [u * s.scale + s.tx, v * s.scale + s.ty];
  }
  function toImage(x, y) {
    const s = state.view;
    return [(x - s.tx) / s.scale, (y - s.ty) / s.scale];
  }
  function eventPoint(ev) {
    const r = canvas.getBoundingClientRect();
    return [ev.clientX - r.left, ev.clientY - r.top];
  }
  function nextLandmarkId() {
    let best = 0;
    for (const lm of items("landmarks")) {
      const n = Number(normId(lm.id));
      if (Number.isInteger(n) && n > best) best = n;
    }
    return best + 1;
  }
  function nextLabelId() {
    const taken = new Set(items("labels").map((l) => normId(l.id).toLowerCase()));
    for (let k = 1; ; k++) if (!taken.has("l" + k)) return "L" + k;
  }
  // Text typed into a number field: a number when it reads as one, else the text itself so that the
  // server's validation names the field and the value (the page never guesses).
  function parseNumber(text) {
    const t = text.trim();
    if (t === "") return null;
    const n = Number(t);
    return Number.isFinite(n) ? n : t;
  }

  // ---------------------------------------------------------------- undo
  function snapshot() { return JSON.stringify({ doc: state.doc, sel: state.sel }); }
  function pushUndo() {
    state.undo.push(snapshot());
    if (state.undo.length > UNDO_DEPTH) state.undo.shift();
    state.redo = [];
  }
  function restore(text) {
    const snap = JSON.parse(text);
    state.doc = snap.doc;
    state.sel = snap.sel;
    changed(true);
  }
  function undo() {
    if (!state.undo.length) return;
    state.redo.push(snapshot());
    restore(state.undo.pop());
  }
  function redo() {
    if (!state.redo.length) return;
    state.undo.push(snapshot());
    restore(state.redo.pop());
  }

  // ---------------------------------------------------------------- edits
  function addAt(kind, u, v) {
    const [w, h] = state.size;
    if (u < -0.5 || v < -0.5 || u > w - 0.5 || v > h - 0.5) {
      showMessage("Click on the plan: that point lies outside the image.");
      return;
    }
    pushUndo();
    const pixel = [round3(u), round3(v)];
    const item = kind === "landmarks" ? { id: nextLandmarkId(), pixel } : { id: nextLabelId(), pixel };
    state.doc[kind].push(item);
    state.sel = { kind, index: state.doc[kind].length - 1 };
    changed(true);
  }
  function deleteSelected() {
    if (!state.sel) return;
    pushUndo();
    state.doc[state.sel.kind].splice(state.sel.index, 1);
    state.sel = null;
    state.error = null;
    changed(true);
  }
  function moveSelected(du, dv) {
    const item = selected();
    if (!item) return;
    pushUndo();
    const [w, h] = state.size;
    item.pixel = [round3(Math.min(w - 0.5, Math.max(-0.5, item.pixel[0] + du))),
                  round3(Math.min(h - 0.5, Math.max(-0.5, item.pixel[1] + dv)))];
    changed(true);
  }

  // ---------------------------------------------------------------- view
  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const r = canvas.getBoundingClientRect();
    canvas.width = Math.max(1, Math.round(r.width * dpr));
    canvas.height = Math.max(1, Math.round(r.height * dpr));
    draw();
  }
  function fit() {
    const r = canvas.getBoundingClientRect();
    const [w, h] = state.size;
    const scale = Math.min(r.width / w, r.height / h) * 0.96;
    state.view = { scale, tx: (r.width - w * scale) / 2, ty: (r.height - h * scale) / 2 };
    draw();
  }
  function zoomAt(x, y, factor) {
    const s = state.view;
    const r = canvas.getBoundingClientRect();
    const minScale = Math.min(r.width / state.size[0], r.height / state.size[1]) * 0.25;
    const scale = Math.min(64, Math.max(minScale, s.scale * factor));
    const [u, v] = toImage(x, y);
    state.view = { scale, tx: x - u * scale, ty: y - v * scale };
    draw();
  }
  function centreOn(item) {
    const r = canvas.getBoundingClientRect();
    const [x, y] = toScreen(item.pixel[0], item.pixel[1]);
    if (x < 20 || y < 20 || x > r.width - 20 || y > r.height - 20) {
      state.view.tx += r.width / 2 - x;
      state.view.ty += r.height / 2 - y;
    }
  }

  // ---------------------------------------------------------------- drawing
  let drawPending = false;
  function draw() {
    if (drawPending) return;
    drawPending = true;
    window.requestAnimationFrame(() => { drawPending = false; paint(); });
  }
  function pickLevel() {
    // The smallest copy that still has at least one of its pixels per screen pixel.
    const dpr = window.devicePixelRatio || 1;
    let best = state.levels[0];
    for (const level of state.levels) if (state.view.scale * dpr * level.factor <= 1.0) best = level;
    return best;
  }
  function paintPlan() {
    const dpr = window.devicePixelRatio || 1;
    const level = pickLevel();
    if (!level) return;
    const s = state.view, f = level.factor;
    const [w, h] = state.size;
    // Only the visible part of the plan is drawn (a 10 000 x 8 000 plan zoomed in stays fast).
    const [u0, v0] = toImage(0, 0);
    const [u1, v1] = toImage(canvas.width / dpr, canvas.height / dpr);
    const su0 = Math.max(-0.5, Math.floor(u0)), sv0 = Math.max(-0.5, Math.floor(v0));
    const su1 = Math.min(w - 0.5, Math.ceil(u1) + 1), sv1 = Math.min(h - 0.5, Math.ceil(v1) + 1);
    if (su1 <= su0 || sv1 <= sv0) return;
    ctx.imageSmoothingEnabled = s.scale < 2;
    const [x0, y0] = toScreen(su0, sv0);
    const sx = (su0 + 0.5) / f, sy = (sv0 + 0.5) / f;
    const sw = (su1 - su0) / f, sh = (sv1 - sv0) / f;
    ctx.drawImage(level.img, sx, sy, sw, sh, x0, y0, (su1 - su0) * s.scale, (sv1 - sv0) * s.scale);
  }
  function text(str, x, y, colour, bold) {
    ctx.font = (bold ? "600 " : "") + "13px system-ui, 'DejaVu Sans', sans-serif";
    ctx.lineWidth = 3.5;
    ctx.strokeStyle = "rgba(255,255,255,0.95)";
    ctx.lineJoin = "round";
    ctx.strokeText(str, x, y);
    ctx.fillStyle = colour;
    ctx.fillText(str, x, y);
  }
  function yawVector(deg) {
    const a = deg * Math.PI / 180;      // counter-clockwise as seen: v grows downwards
    return [Math.cos(a), -Math.sin(a)];
  }
  function arrow(x, y, dx, dy, len, colour, width) {
    const ex = x + dx * len, ey = y + dy * len;
    ctx.strokeStyle = colour;
    ctx.fillStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(ex, ey); ctx.stroke();
    const hx = -dx * 9, hy = -dy * 9;
    ctx.beginPath();
    ctx.moveTo(ex, ey);
    ctx.lineTo(ex + hx - hy * 0.55, ey + hy + hx * 0.55);
    ctx.lineTo(ex + hx + hy * 0.55, ey + hy - hx * 0.55);
    ctx.closePath(); ctx.fill();
    return [ex, ey];
  }
  function errorIndex(kind) {
    if (!state.error || !state.error.field) return -1;
    const m = /^(landmarks|labels)\[(\d+)\]/.exec(state.error.field);
    return m && m[1] === kind ? Number(m[2]) : -1;
  }
  function paintLabels() {
    const bad = errorIndex("labels");
    items("labels").forEach((lab, k) => {
      const [x, y] = toScreen(lab.pixel[0], lab.pixel[1]);
      const isSel = state.sel && state.sel.kind === "labels" && state.sel.index === k;
      const cal = calibFor("labels", lab);
      if (cal && cal.r95_px) {
        ctx.setLineDash([5, 4]);
        ctx.strokeStyle = "#1f5fbf"; ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.arc(x, y, Math.max(3, cal.r95_px * state.view.scale), 0, 2 * Math.PI); ctx.stroke();
        ctx.setLineDash([]);
      }
      const colour = k === bad ? "#c62828" : "#1f5fbf";
      if (typeof lab.yaw_deg === "number") {
        const [dx, dy] = yawVector(lab.yaw_deg);
        arrow(x, y, dx, dy, isSel ? HANDLE_LEN : ARROW_LEN, colour, isSel ? 2.5 : 2);
      }
      ctx.fillStyle = "#fff"; ctx.strokeStyle = colour; ctx.lineWidth = isSel ? 3 : 2;
      ctx.beginPath(); ctx.rect(x - 6, y - 6, 12, 12); ctx.fill(); ctx.stroke();
      if (isSel) {
        const [dx, dy] = yawVector(typeof lab.yaw_deg === "number" ? lab.yaw_deg : 0);
        ctx.fillStyle = typeof lab.yaw_deg === "number" ? colour : "rgba(31,95,191,0.35)";
        ctx.beginPath(); ctx.arc(x + dx * HANDLE_LEN, y + dy * HANDLE_LEN, 6, 0, 2 * Math.PI); ctx.fill();
        ctx.strokeStyle = "#ffd400"; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.rect(x - 10, y - 10, 20, 20); ctx.stroke();
      }
      text(String(lab.id), x + 10, y - 8, colour, true);
    });
  }
  function paintLandmarks() {
    const bad = errorIndex("landmarks");
    items("landmarks").forEach((lm, k) => {
      const [x, y] = toScreen(lm.pixel[0], lm.pixel[1]);
      const isSel = state.sel && state.sel.kind === "landmarks" && state.sel.index === k;
      const cal = calibFor("landmarks", lm);
      if (cal && cal.fitted_px) {
        const [fx, fy] = toScreen(cal.fitted_px[0], cal.fitted_px[1]);
        if (Math.hypot(fx - x, fy - y) > 3) {
          ctx.setLineDash([4, 3]);
          ctx.strokeStyle = cal.inlier === false ? "#c62828" : "#1a7f37"; ctx.lineWidth = 1.5;
          ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(fx, fy); ctx.stroke();
          ctx.setLineDash([]);
          ctx.beginPath(); ctx.moveTo(fx - 6, fy - 6); ctx.lineTo(fx + 6, fy + 6);
          ctx.moveTo(fx + 6, fy - 6); ctx.lineTo(fx - 6, fy + 6); ctx.stroke();
        }
      }
      if (cal) {
        ctx.strokeStyle = cal.inlier === false ? "#c62828" : "#1a7f37";
        ctx.lineWidth = 3;
        ctx.beginPath(); ctx.arc(x, y, 12, 0, 2 * Math.PI); ctx.stroke();
      }
      ctx.fillStyle = k === bad ? "#c62828" : "#ffd400";
      ctx.strokeStyle = "#1d2430"; ctx.lineWidth = isSel ? 3 : 1.5;
      ctx.beginPath(); ctx.arc(x, y, 7, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(x - 3, y); ctx.lineTo(x + 3, y); ctx.moveTo(x, y - 3); ctx.lineTo(x, y + 3);
      ctx.lineWidth = 1.2; ctx.stroke();
      if (isSel) {
        ctx.strokeStyle = "#1f5fbf"; ctx.lineWidth = 2.5;
        ctx.beginPath(); ctx.arc(x, y, 16, 0, 2 * Math.PI); ctx.stroke();
      }
      let caption = String(lm.id);
      if (cal && cal.residual_m !== null) caption += "  " + fmtMetres(cal.residual_m);
      text(caption, x + 14, y + 4, k === bad ? "#c62828" : "#1d2430", true);
    });
  }
  function fmtMetres(m) {
    if (m === null || m === undefined) return "–";
    return m < 1 ? (m * 1000).toFixed(m < 0.01 ? 1 : 0) + " mm" : m.toFixed(2) + " m";
  }
  function paint() {
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    if (!state.doc) return;
    const [x0, y0] = toScreen(-0.5, -0.5);
    ctx.fillStyle = "#fff";
    ctx.fillRect(x0, y0, state.size[0] * state.view.scale, state.size[1] * state.view.scale);
    paintPlan();
    ctx.strokeStyle = "#4a5160"; ctx.lineWidth = 1;
    ctx.strokeRect(x0, y0, state.size[0] * state.view.scale, state.size[1] * state.view.scale);
    paintLabels();
    paintLandmarks();
    paintStatus();
  }
  function paintStatus() {
    const modes = { select: "select", landmark: "add landmark", label: "add label" };
    let msg = `${modes[state.mode]} · zoom ${Math.round(state.view.scale * 100)} %`;
    if (state.cursor) msg += ` · u ${state.cursor[0].toFixed(1)}, v ${state.cursor[1].toFixed(1)}`;
    msg += ` · plan ${state.size[0]} × ${state.size[1]} px`;
    $("status").textContent = msg;
  }

  // ---------------------------------------------------------------- hit testing
  function hitMark(x, y) {
    let best = null, bestD = HIT_RADIUS;
    for (const kind of ["landmarks", "labels"]) {
      items(kind).forEach((item, index) => {
        const [sx, sy] = toScreen(item.pixel[0], item.pixel[1]);
        const d = Math.hypot(sx - x, sy - y);
        if (d <= bestD) { best = { kind, index }; bestD = d; }
      });
    }
    return best;
  }
  function hitYawHandle(x, y) {
    if (!state.sel || state.sel.kind !== "labels") return false;
    const lab = selected();
    const [sx, sy] = toScreen(lab.pixel[0], lab.pixel[1]);
    const [dx, dy] = yawVector(typeof lab.yaw_deg === "number" ? lab.yaw_deg : 0);
    return Math.hypot(sx + dx * HANDLE_LEN - x, sy + dy * HANDLE_LEN - y) <= HIT_RADIUS;
  }

  // ---------------------------------------------------------------- pointer
  let drag = null;   // {type: "pan"|"move"|"yaw"|"add", start: [x, y], moved, ...}
  canvas.addEventListener("pointerdown", (ev) => {
    if (!state.doc) return;
    canvas.focus();
    const p = eventPoint(ev);
    canvas.setPointerCapture(ev.pointerId);
    if (ev.button !== 0) { drag = { type: "pan", start: p, view: Object.assign({}, state.view), moved: false }; return; }
    if (hitYawHandle(p[0], p[1])) { drag = { type: "yaw", start: p, moved: false }; return; }
    const hit = hitMark(p[0], p[1]);
    if (hit) {
      select(hit);
      const item = selected();
      drag = { type: "move", start: p, moved: false, origin: item.pixel.slice() };
      return;
    }
    drag = { type: state.mode === "select" ? "pan" : "add", start: p, view: Object.assign({}, state.view), moved: false };
  });
  canvas.addEventListener("pointermove", (ev) => {
    const p = eventPoint(ev);
    state.cursor = toImage(p[0], p[1]);
    if (!drag) { paintStatus(); return; }
    const dx = p[0] - drag.start[0], dy = p[1] - drag.start[1];
    if (!drag.moved && Math.hypot(dx, dy) < CLICK_SLOP) return;
    if (!drag.moved && (drag.type === "move" || drag.type === "yaw")) pushUndo();
    drag.moved = true;
    if (drag.type === "pan" || drag.type === "add") {
      drag.type = "pan";
      canvas.classList.add("dragging");
      state.view = { scale: drag.view.scale, tx: drag.view.tx + dx, ty: drag.view.ty + dy };
      draw();
    } else if (drag.type === "move") {
      const item = selected();
      const [w, h] = state.size;
      const u = drag.origin[0] + dx / state.view.scale, v = drag.origin[1] + dy / state.view.scale;
      item.pixel = [round3(Math.min(w - 0.5, Math.max(-0.5, u))), round3(Math.min(h - 0.5, Math.max(-0.5, v)))];
      changed(false);
    } else if (drag.type === "yaw") {
      const lab = selected();
      const [sx, sy] = toScreen(lab.pixel[0], lab.pixel[1]);
      let deg = Math.atan2(-(p[1] - sy), p[0] - sx) * 180 / Math.PI;
      if (!ev.shiftKey) deg = Math.round(deg / 5) * 5;   // 5° steps; Shift for whole degrees
      lab.yaw_deg = Math.round(deg) === -180 ? 180 : Math.round(deg);
      changed(false);
    }
  });
  function endDrag(ev) {
    if (!drag) return;
    const d = drag;
    drag = null;
    canvas.classList.remove("dragging");
    if (ev.type === "pointercancel") return;
    if (d.type === "add" && !d.moved) {
      const [u, v] = toImage(d.start[0], d.start[1]);
      addAt(state.mode === "landmark" ? "landmarks" : "labels", u, v);
    } else if (d.type === "pan" && !d.moved && ev.button === 0) {
      select(null);
    } else if (d.moved && (d.type === "move" || d.type === "yaw")) {
      changed(true);
    }
  }
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  canvas.addEventListener("pointerleave", () => { state.cursor = null; paintStatus(); });
  canvas.addEventListener("contextmenu", (ev) => ev.preventDefault());
  canvas.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    const p = eventPoint(ev);
    const delta = ev.deltaMode === 1 ? ev.deltaY * 32 : ev.deltaY;
    zoomAt(p[0], p[1], Math.exp(-delta * 0.0015));
  }, { passive: false });

  // ---------------------------------------------------------------- keyboard
  document.addEventListener("keydown", (ev) => {
    const inField = ev.target instanceof HTMLInputElement;
    const ctrl = ev.ctrlKey || ev.metaKey;
    const key = ev.key.toLowerCase();
    if (ctrl && key === "s") { ev.preventDefault(); save(); return; }
    if (inField) {
      if (ev.key === "Escape") ev.target.blur();
      if (ev.key === "Enter") { ev.preventDefault(); ev.target.blur(); }
      return;
    }
    if (ctrl && key === "z" && !ev.shiftKey) { ev.preventDefault(); undo(); return; }
    if (ctrl && (key === "y" || (key === "z" && ev.shiftKey))) { ev.preventDefault(); redo(); return; }
    if (ctrl || ev.altKey) return;
    const step = ev.shiftKey ? 10 : 1;
    const moves = { arrowleft: [-1, 0], arrowright: [1, 0], arrowup: [0, -1], arrowdown: [0, 1] };
    if (key in moves && (document.activeElement === canvas || document.activeElement === document.body)) {
      ev.preventDefault();
      const [mx, my] = moves[key];
      if (state.sel) moveSelected(mx * step, my * step);
      else { state.view.tx -= mx * 60; state.view.ty -= my * 60; draw(); }
      return;
    }
    if (ev.target instanceof HTMLButtonElement && (ev.key === "Enter" || ev.key === " ")) return;
    switch (key) {
      case "v": case "1": case "escape": setMode("select"); if (key === "escape") select(null); break;
      case "l": case "2": setMode("landmark"); break;
      case "b": case "3": setMode("label"); break;
      case "delete": case "backspace": ev.preventDefault(); deleteSelected(); break;
      case "+": case "=": { const r = canvas.getBoundingClientRect(); zoomAt(r.width / 2, r.height / 2, 1.25); break; }
      case "-": case "_": { const r = canvas.getBoundingClientRect(); zoomAt(r.width / 2, r.height / 2, 0.8); break; }
      case "0": fit(); break;
      case "enter":
        if (state.mode !== "select" && document.activeElement === canvas) {
          const r = canvas.getBoundingClientRect();
          const [u, v] = toImage(r.width / 2, r.height / 2);
          addAt(state.mode === "landmark" ? "landmarks" : "labels", u, v);
        }
        break;
      default: return;
    }
  });

  // ---------------------------------------------------------------- side panel
  function setMode(mode) {
    state.mode = mode;
    for (const b of document.querySelectorAll("[data-mode]")) b.setAttribute("aria-pressed", String(b.dataset.mode === mode));
    canvas.classList.toggle("add", mode !== "select");
    paintStatus();
  }
  function select(sel) {
    state.sel = sel;
    if (sel) centreOn(selected());
    renderSide();
    draw();
  }
  function showMessage(msg, info) {
    const el = $("message");
    el.hidden = !msg;
    el.textContent = msg || "";
    el.classList.toggle("info", Boolean(info));
  }
  function setSaveState() {
    const el = $("save-state");
    let st, label;
    if (state.doc === null) { st = "loading"; label = "Loading…"; }
    else if (state.saving) { st = "saving"; label = "Saving…"; }
    else if (state.error && dirty()) { st = "error"; label = "Not saved: see the error"; }
    else if (dirty()) { st = "unsaved"; label = "Not saved"; }
    else { st = "saved"; label = "All changes saved"; }
    el.dataset.state = st;
    el.textContent = label;
    $("undo").disabled = !state.undo.length;
    $("redo").disabled = !state.redo.length;
    $("delete").disabled = !state.sel;
  }
  // Which input shows the error for a server field path like "landmarks[1].world".
  function errorSlot(field) {
    const m = /^(landmarks|labels)\[(\d+)\](?:\.(\w+))?/.exec(field || "");
    if (m) {
      const prefix = m[1] === "landmarks" ? "lm" : "lb";
      const prop = { yaw_deg: "yaw" }[m[3]] || m[3];
      const known = m[1] === "landmarks" ? ["id", "pixel", "world"] : ["id", "name", "aliases", "pixel", "yaw"];
      return { kind: m[1], index: Number(m[2]), slot: known.includes(prop) ? `${prefix}-${prop}-error` : `${prefix}-error` };
    }
    const plan = { nominal_resolution: "plan-res-error", occupied_thresh: "plan-occ-error", free_thresh: "plan-free-error" };
    return field in plan ? { slot: plan[field] } : null;
  }
  function renderErrors() {
    for (const el of document.querySelectorAll("p.error")) { el.hidden = true; el.textContent = ""; }
    for (const el of document.querySelectorAll("input.invalid")) el.classList.remove("invalid");
    if (!state.error) return;
    const where = errorSlot(state.error.field);
    if (!where) return;
    if (where.kind && !(state.sel && state.sel.kind === where.kind && state.sel.index === where.index)) return;
    const el = $(where.slot);
    el.hidden = false;
    el.textContent = state.error.message;
    const input = el.previousElementSibling;
    if (input) for (const i of (input.tagName === "FIELDSET" ? input.querySelectorAll("input") : [input])) i.classList.add("invalid");
    if (where.slot.startsWith("plan-")) $("plan-settings").open = true;
  }
  function setValue(id, value) {
    const el = $(id);
    if (document.activeElement !== el) el.value = value;
  }
  function numText(x) { return x === null || x === undefined ? "" : String(x); }
  function calibHtml(kind, item) {
    const cal = calibFor(kind, item);
    if (!cal) return null;
    const box = document.createElement("div");
    const line = (label, value, cls) => {
      const p = document.createElement("div");
      p.textContent = label + ": ";
      const s = document.createElement("span");
      s.textContent = value;
      if (cls) s.className = cls;
      p.appendChild(s);
      box.appendChild(p);
    };
    if (kind === "landmarks") {
      line("Fit", cal.inlier === false ? "left out (outlier)" : "inlier", cal.inlier === false ? "outlier" : "inlier");
      line("Residual", fmtMetres(cal.residual_m));
      line("Leave-one-out residual", fmtMetres(cal.loo_residual_m));
      if (cal.n !== null) line("Observations", String(cal.n));
      if (cal.fitted_px) line("Fitted position", `u ${cal.fitted_px[0].toFixed(1)}, v ${cal.fitted_px[1].toFixed(1)}`);
    } else {
      line("95 % placement radius", cal.r95_m === null ? "not computed" : fmtMetres(cal.r95_m));
    }
    return box;
  }
  function renderForm() {
    const item = selected();
    const kind = state.sel ? state.sel.kind : null;
    $("no-selection").hidden = Boolean(item);
    $("landmark-form").hidden = kind !== "landmarks";
    $("label-form").hidden = kind !== "labels";
    if (kind === "landmarks") {
      setValue("lm-id", String(item.id));
      setValue("lm-u", numText(item.pixel[0]));
      setValue("lm-v", numText(item.pixel[1]));
      const w = item.world || [];
      setValue("lm-wx", numText(w[0])); setValue("lm-wy", numText(w[1])); setValue("lm-wz", numText(w[2]));
      const box = calibHtml(kind, item), slot = $("lm-calibration");
      slot.hidden = !box; slot.replaceChildren(...(box ? [box] : []));
      const cal = calibFor(kind, item);
      $("lm-snap").hidden = !(cal && cal.fitted_px &&
        Math.hypot(cal.fitted_px[0] - item.pixel[0], cal.fitted_px[1] - item.pixel[1]) >= 0.5);
    } else if (kind === "labels") {
      setValue("lb-id", String(item.id));
      setValue("lb-name", item.name === undefined ? "" : String(item.name));
      setValue("lb-aliases", (item.aliases || []).join(", "));
      setValue("lb-u", numText(item.pixel[0]));
      setValue("lb-v", numText(item.pixel[1]));
      setValue("lb-yaw", numText(item.yaw_deg));
      const box = calibHtml(kind, item), slot = $("lb-calibration");
      slot.hidden = !box; slot.replaceChildren(...(box ? [box] : []));
    }
    if (state.doc) {
      setValue("plan-res", numText(state.doc.nominal_resolution));
      setValue("plan-occ", numText(state.doc.occupied_thresh));
      setValue("plan-free", numText(state.doc.free_thresh));
    }
  }
  function renderList(kind, listId, countId) {
    const ul = $(listId);
    const bad = errorIndex(kind);
    const rows = items(kind).map((item, k) => {
      const li = document.createElement("li");
      const b = document.createElement("button");
      b.type = "button";
      b.dataset.testid = `${kind === "landmarks" ? "landmark" : "label"}-item-${k}`;
      b.id = b.dataset.testid;
      b.dataset.index = String(k);
      if (state.sel && state.sel.kind === kind && state.sel.index === k) b.setAttribute("aria-current", "true");
      if (k === bad) b.classList.add("has-error");
      const id = document.createElement("span"); id.className = "id"; id.textContent = String(item.id);
      const where = document.createElement("span"); where.className = "where";
      where.textContent = kind === "labels" && item.name ? item.name : `(${fmt(item.pixel[0], 1)}, ${fmt(item.pixel[1], 1)})`;
      b.append(id, where);
      const cal = calibFor(kind, item);
      if (cal) {
        const c = document.createElement("span");
        if (kind === "landmarks") {
          c.className = "cal " + (cal.inlier === false ? "outlier" : "inlier");
          c.textContent = (cal.inlier === false ? "outlier " : "") + fmtMetres(cal.residual_m);
        } else if (cal.r95_m !== null) {
          c.className = "cal"; c.textContent = "r95 " + fmtMetres(cal.r95_m);
        }
        b.append(c);
      }
      b.addEventListener("click", () => select({ kind, index: k }));
      li.appendChild(b);
      return li;
    });
    ul.replaceChildren(...rows);
    $(countId).textContent = String(rows.length);
  }
  function renderSide() {
    renderForm();
    renderList("landmarks", "landmark-list", "landmark-count");
    renderList("labels", "label-list", "label-count");
    renderErrors();
    setSaveState();
  }
  // Called after every change of the layout; `final` marks the end of a gesture (list and form refresh).
  function changed(final) {
    if (final) renderSide(); else { renderForm(); setSaveState(); }
    draw();
  }

  // Form inputs edit the selected mark. The first keystroke after focusing a field records one undo step.
  let fieldUndoPending = false;
  function bindField(id, apply) {
    const el = $(id);
    el.addEventListener("focus", () => { fieldUndoPending = true; });
    el.addEventListener("input", () => {
      const item = selected();
      if (!item && !id.startsWith("plan-")) return;
      if (fieldUndoPending) { pushUndo(); fieldUndoPending = false; }
      apply(item, el.value);
      if (state.error && errorSlot(state.error.field) && errorSlot(state.error.field).slot === `${id.replace(/-(u|v)$/, "-pixel").replace(/-w[xyz]$/, "-world")}-error`) {
        state.error = null;
        showMessage("");
        renderErrors();
      }
      renderList("landmarks", "landmark-list", "landmark-count");
      renderList("labels", "label-list", "label-count");
      setSaveState();
      draw();
    });
  }
  function setOptional(item, key, value) { if (value === null || value === "") delete item[key]; else item[key] = value; }
  function pixelSetter(axis) {
    return (item, v) => { const x = parseNumber(v); item.pixel[axis] = x === null ? "" : x; };
  }
  function worldSetter() {
    return (item) => {
      const vals = ["lm-wx", "lm-wy", "lm-wz"].map((id) => parseNumber($(id).value));
      if (vals[0] === null && vals[1] === null && vals[2] === null) { delete item.world; return; }
      const w = [vals[0] === null ? "" : vals[0], vals[1] === null ? "" : vals[1]];
      if (vals[2] !== null) w.push(vals[2]);
      item.world = w;
    };
  }
  bindField("lm-id", (item, v) => { const t = v.trim(); item.id = /^\d+$/.test(t) && t.length < 16 ? Number(t) : t; });
  bindField("lm-u", pixelSetter(0));
  bindField("lm-v", pixelSetter(1));
  for (const id of ["lm-wx", "lm-wy", "lm-wz"]) bindField(id, worldSetter());
  bindField("lb-id", (item, v) => { item.id = v.trim(); });
  bindField("lb-name", (item, v) => setOptional(item, "name", v.trim()));
  bindField("lb-aliases", (item, v) => {
    const list = v.split(",").map((a) => a.trim()).filter((a) => a);
    if (list.length) item.aliases = list; else delete item.aliases;
  });
  bindField("lb-u", pixelSetter(0));
  bindField("lb-v", pixelSetter(1));
  bindField("lb-yaw", (item, v) => setOptional(item, "yaw_deg", parseNumber(v)));
  bindField("plan-res", (_, v) => { state.doc.nominal_resolution = parseNumber(v); });
  bindField("plan-occ", (_, v) => { const x = parseNumber(v); state.doc.occupied_thresh = x === null ? "" : x; });
  bindField("plan-free", (_, v) => { const x = parseNumber(v); state.doc.free_thresh = x === null ? "" : x; });
  for (const f of ["landmark-form", "label-form", "plan-form"]) $(f).addEventListener("submit", (ev) => ev.preventDefault());

  $("lm-snap").addEventListener("click", () => {
    const item = selected(), cal = calibFor("landmarks", item);
    if (!cal || !cal.fitted_px) return;
    pushUndo();
    item.pixel = [round3(cal.fitted_px[0]), round3(cal.fitted_px[1])];
    changed(true);
  });
  for (const b of document.querySelectorAll("[data-mode]")) b.addEventListener("click", () => setMode(b.dataset.mode));
  $("undo").addEventListener("click", undo);
  $("redo").addEventListener("click", redo);
  $("delete").addEventListener("click", deleteSelected);
  $("zoom-fit").addEventListener("click", fit);
  $("save").addEventListener("click", save);

  // ---------------------------------------------------------------- save / load
  async function save() {
    if (!state.doc || state.saving) return;
    const sent = JSON.stringify(state.doc);
    state.saving = true;
    setSaveState();
    let reply = null, status = 0;
    try {
      const resp = await api("/api/layout", { method: "PUT", headers: { "Content-Type": "application/json" }, body: sent });
      status = resp.status;
      reply = await resp.json().catch(() => null);
    } catch (err) {
      reply = { error: "the editor's server does not answer (was 'mapcal edit' stopped?)" };
    }
    state.saving = false;
    if (status === 200 && reply) {
      delete reply.image_size;
      if (JSON.stringify(state.doc) === sent) {   // nothing changed while saving: take the server's form
        state.doc = reply;
        state.savedJSON = JSON.stringify(reply);
      } else {
        state.savedJSON = sent;
      }
      state.error = null;
      showMessage(`Saved ${state.file}.`, true);
    } else {
      const message = (reply && reply.error) || `save failed (HTTP ${status})`;
      state.error = { message, field: reply && reply.field ? reply.field : "" };
      showMessage("Not saved: " + message);
      const where = errorSlot(state.error.field);
      if (where && where.kind && state.doc[where.kind][where.index]) {
        state.sel = { kind: where.kind, index: where.index };
        centreOn(selected());
      }
    }
    renderSide();
    draw();
  }

  window.addEventListener("beforeunload", (ev) => {
    if (dirty()) { ev.preventDefault(); ev.returnValue = ""; }
  });

  async function buildLevels(img) {
    state.levels = [{ img, factor: 1 }];
    let factor = 1, w = img.naturalWidth, h = img.naturalHeight;
    if (typeof createImageBitmap !== "function") return;
    while (Math.max(w, h) > MAX_LEVEL_SIDE) {
      factor *= 2; w = Math.ceil(w / 2); h = Math.ceil(h / 2);
      try {
        const bmp = await createImageBitmap(img, { resizeWidth: Math.ceil(img.naturalWidth / factor),
                                                   resizeHeight: Math.ceil(img.naturalHeight / factor),
                                                   resizeQuality: "medium" });
        state.levels.push({ img: bmp, factor: img.naturalWidth / bmp.width });
      } catch (err) { return; }
    }
  }

  async function load() {
    const [layoutResp, calibResp] = await Promise.all([api("/api/layout"), api("/api/calibration")]);
    const layout = await layoutResp.json();
    if (!layoutResp.ok) { showMessage("Cannot open the layout: " + layout.error); return; }
    state.calib = calibResp.ok ? await calibResp.json() : null;
    state.size = layout.image_size;
    delete layout.image_size;
    state.doc = layout;
    state.savedJSON = JSON.stringify(layout);
    $("plan-image").textContent = `Plan image: ${layout.image} (${state.size[0]} × ${state.size[1]} px)`;
    if (state.calib) {
      const c = state.calib, out = c.landmarks.filter((l) => l.inlier === false).length;
      $("calibration-panel").hidden = false;
      $("calibration-summary").title = c.folder;
      $("calibration-summary").textContent = `${c.folder.split(/[\\/]/).pop()}: ${c.method || "?"} / ${c.model || "?"}, rms residual ` +
        `${fmtMetres(c.rms_residual_m)}, ${c.landmarks.length} landmarks (${out} left out).`;
      const warnings = $("calibration-warnings");
      warnings.replaceChildren(...(c.warnings || []).map((w) => {
        const li = document.createElement("li");
        li.textContent = w;
        return li;
      }));
      warnings.hidden = !(c.warnings || []).length;
    }
    const img = new Image();
    img.decoding = "async";
    img.src = "/api/image?token=" + encodeURIComponent(TOKEN);
    await img.decode().catch(() => showMessage("The plan image cannot be shown by this browser."));
    await buildLevels(img);
    resize();
    fit();
    renderSide();
    document.body.dataset.ready = "true";
  }

  window.addEventListener("resize", resize);
  // A small, stable hook for tests and for the curious: coordinates and the current layout.
  window.mapcalEditor = {
    toScreen, toImage, state,
    repaint: paint,          // draw now (benchmarks/editor_paint.py times it)
    canvasPoint(u, v) {
      const r = canvas.getBoundingClientRect();
      const [x, y] = toScreen(u, v);
      return { x: x + r.left, y: y + r.top };
    },
  };
  state.file = $("file-name").textContent.trim() || "the layout";
  load().catch((err) => showMessage("Cannot load the editor: " + err));
})();

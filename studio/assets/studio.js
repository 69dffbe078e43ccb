// morpho studio page: the editor, render, array and waves views over the JSON API
// (docs/studio.md). No external scripts: everything here is served by the binary.
"use strict";
const $ = (id) => document.getElementById(id);
const S = {
  doc: { width: 64, height: 64, triangles: [] },
  pending: [], undo: [], redo: [], zoom: 4, pan: [0, 0], sel: null, drag: null, panning: null,
  job: null, cellSel: 0, array: null,
};

function status(msg, error) {
  const s = $("status");
  s.textContent = msg;
  s.className = error ? "error" : "";
}

async function api(method, path, body, raw) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.body = raw ? body : JSON.stringify(body);
    opts.headers["Content-Type"] = raw ? "application/octet-stream" : "application/json";
  }
  const r = await fetch(path, opts);
  const j = await r.json().catch(() => ({ error: "HTTP " + r.status }));
  if (!r.ok) { status(j.error || "HTTP " + r.status, true); throw new Error(j.error); }
  return j;
}

// ---- editor -------------------------------------------------------------------------
function hex(c) {
  return "#" + c.map((v) => Math.round(v * 255).toString(16).padStart(2, "0")).join("");
}
function rgb(h) {
  return [1, 3, 5].map((i) => parseInt(h.substr(i, 2), 16) / 255);
}
function snapshot() {
  S.undo.push(JSON.stringify(S.doc));
  if (S.undo.length > 200) S.undo.shift();
  S.redo = [];
}
function setDoc(d) {
  S.doc = d; S.pending = []; S.sel = null;
  $("doc-w").value = d.width; $("doc-h").value = d.height;
  fit();
}
function newVertex(x, y) {
  return { x, y, z: parseFloat($("depth").value) || 0, n: [0, 0, 1], c: rgb($("color").value) };
}
// The view: a fixed-size canvas showing the scene at S.zoom, shifted by S.pan (screen px).
const VIEW_W = 720, VIEW_H = 540;
function fit() {
  const d = S.doc;
  // The largest power of two (1/16..32) at which the whole scene shows, centred.
  let z = 32;
  while (z > 1 / 16 && (d.width * z > VIEW_W - 16 || d.height * z > VIEW_H - 16)) z /= 2;
  S.zoom = z;
  S.pan = [Math.round((VIEW_W - d.width * z) / 2), Math.round((VIEW_H - d.height * z) / 2)];
  draw();
}
// Zoom by `f` about the screen point (cx, cy) of the canvas (default its centre).
function zoomBy(f, cx, cy) {
  const z = Math.min(32, Math.max(1 / 16, S.zoom * f));
  if (cx === undefined) { cx = VIEW_W / 2; cy = VIEW_H / 2; }
  S.pan = [cx - (cx - S.pan[0]) * z / S.zoom, cy - (cy - S.pan[1]) * z / S.zoom];
  S.zoom = z;
  draw();
}
// Canvas pixel (x, y) of the scene → client coordinates (for scripts and checks).
function toScreen(x, y) {
  const r = $("canvas").getBoundingClientRect();
  return [r.left + S.pan[0] + x * S.zoom, r.top + S.pan[1] + y * S.zoom];
}
function point(ev) {
  const r = $("canvas").getBoundingClientRect();
  let x = (ev.clientX - r.left - S.pan[0]) / S.zoom, y = (ev.clientY - r.top - S.pan[1]) / S.zoom;
  if ($("snap").checked) { x = Math.round(x); y = Math.round(y); }
  return [x, y];
}
function nearVertex(x, y) {
  const lim = 6 / S.zoom;
  for (let t = S.doc.triangles.length - 1; t >= 0; t--)
    for (let k = 0; k < 3; k++) {
      const v = S.doc.triangles[t].v[k];
      if (Math.abs(v.x - x) <= lim && Math.abs(v.y - y) <= lim) return [t, k];
    }
  return null;
}
function inside(t, x, y) {
  const [a, b, c] = t.v;
  const s = (p, q) => (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x);
  const d1 = s(a, b), d2 = s(b, c), d3 = s(c, a);
  return (d1 >= 0 && d2 >= 0 && d3 >= 0) || (d1 <= 0 && d2 <= 0 && d3 <= 0);
}
function draw() {
  const cv = $("canvas"), z = S.zoom, d = S.doc;
  cv.width = VIEW_W; cv.height = VIEW_H;
  const g = cv.getContext("2d");
  g.fillStyle = "#333"; g.fillRect(0, 0, cv.width, cv.height);
  g.translate(S.pan[0], S.pan[1]);
  g.fillStyle = "#000"; g.fillRect(0, 0, d.width * z, d.height * z);
  if (z >= 4) {
    g.strokeStyle = "#1b1b1b"; g.lineWidth = 1; g.beginPath();
    for (let i = 0; i <= d.width; i++) { g.moveTo(i * z + 0.5, 0); g.lineTo(i * z + 0.5, d.height * z); }
    for (let j = 0; j <= d.height; j++) { g.moveTo(0, j * z + 0.5); g.lineTo(d.width * z, j * z + 0.5); }
    g.stroke();
  }
  // Far first (depth larger = nearer), as the Z-buffer would show them.
  const order = d.triangles.map((t, i) => i)
    .sort((a, b) => avgZ(d.triangles[a]) - avgZ(d.triangles[b]));
  for (const i of order) {
    const t = d.triangles[i];
    const c = [0, 1, 2].map((ch) => (t.v[0].c[ch] + t.v[1].c[ch] + t.v[2].c[ch]) / 3);
    g.fillStyle = hex(c); g.globalAlpha = 0.85;
    g.beginPath(); g.moveTo(t.v[0].x * z, t.v[0].y * z);
    g.lineTo(t.v[1].x * z, t.v[1].y * z); g.lineTo(t.v[2].x * z, t.v[2].y * z); g.closePath();
    g.fill(); g.globalAlpha = 1;
    g.strokeStyle = S.sel && S.sel[0] === i ? "#ff0" : "#888"; g.stroke();
    for (const v of t.v) { g.fillStyle = hex(v.c); g.fillRect(v.x * z - 3, v.y * z - 3, 6, 6); }
  }
  if (S.sel && S.sel[1] !== null && S.sel[1] !== undefined && d.triangles[S.sel[0]]) {
    const v = d.triangles[S.sel[0]].v[S.sel[1]];
    g.strokeStyle = "#ff0"; g.lineWidth = 2; g.strokeRect(v.x * z - 5, v.y * z - 5, 10, 10);
    g.lineWidth = 1;
  }
  g.fillStyle = "#0ff";
  for (const v of S.pending) g.fillRect(v.x * z - 3, v.y * z - 3, 6, 6);
  $("tri-count").textContent = d.triangles.length;
  $("pending").textContent = S.pending.length;
  $("zoom").textContent = (z >= 1 ? z : "1/" + 1 / z) + "×";
  showSelection();
}
function avgZ(t) { return (t.v[0].z + t.v[1].z + t.v[2].z) / 3; }
function showSelection() {
  const el = $("selection");
  const tr = S.sel && S.doc.triangles[S.sel[0]];
  $("vertex").disabled = !tr;
  if (!tr) { S.sel = null; el.textContent = "nothing selected"; return; }
  const [t, k] = S.sel, one = k !== undefined && k !== null;
  el.textContent = "triangle " + t + (one ? ", vertex " + k : " (all three vertices)") + ": " +
    tr.v.map((v) => "(" + v.x + ", " + v.y + ", z " + v.z + ")").join(" ");
  // The vertex panel shows the selected vertex (or the triangle's first).
  const v = tr.v[one ? k : 0];
  $("v-color").value = hex(v.c); $("v-depth").value = v.z;
  ["v-nx", "v-ny", "v-nz"].forEach((id, i) => { $(id).value = +v.n[i].toFixed(4); });
}
// The vertices the vertex panel edits: the selected one, or the selected triangle's three.
function targets() {
  if (!S.sel || !S.doc.triangles[S.sel[0]]) return [];
  const [t, k] = S.sel, tr = S.doc.triangles[t];
  return k === null || k === undefined ? tr.v : [tr.v[k]];
}
function applyVertex() {
  const vs = targets();
  if (!vs.length) return;
  const n = ["v-nx", "v-ny", "v-nz"].map((id) => parseFloat($(id).value));
  const z = parseFloat($("v-depth").value);
  if (n.some((x) => !isFinite(x)) || !isFinite(z)) { status("normal and depth must be numbers", true); return; }
  snapshot();
  for (const v of vs) { v.c = rgb($("v-color").value); v.z = z; v.n = n; }
  draw();
}
// The selected triangle's face normal (world coordinates: y up) on the vertices edited.
function faceNormal() {
  if (!S.sel || !S.doc.triangles[S.sel[0]]) return;
  const H = S.doc.height, [a, b, c] = S.doc.triangles[S.sel[0]].v.map((v) => [v.x, H - v.y, v.z]);
  const u = [0, 1, 2].map((i) => b[i] - a[i]), w = [0, 1, 2].map((i) => c[i] - a[i]);
  let n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
  const l = Math.hypot(...n);
  if (!l) { status("a degenerate triangle has no face normal", true); return; }
  n = n.map((x) => x / l);
  if (n[2] < 0) n = n.map((x) => -x);
  ["v-nx", "v-ny", "v-nz"].forEach((id, i) => { $(id).value = +n[i].toFixed(4); });
  applyVertex();
}
function onDown(ev) {
  // Pan: the middle button, shift+drag, or the pan mode.
  if (ev.button === 1 || ev.shiftKey || $("mode").value === "pan") {
    ev.preventDefault();
    S.panning = { x: ev.clientX, y: ev.clientY, pan: S.pan.slice() };
    return;
  }
  const [x, y] = point(ev);
  const nv = nearVertex(x, y);
  if (nv) { snapshot(); S.sel = nv; S.drag = nv; draw(); return; }
  if ($("mode").value === "select") {
    S.sel = null;
    for (let t = S.doc.triangles.length - 1; t >= 0; t--)
      if (inside(S.doc.triangles[t], x, y)) { S.sel = [t, null]; break; }
    draw(); return;
  }
  S.pending.push(newVertex(x, y));
  if (S.pending.length === 3) {
    snapshot();
    S.doc.triangles.push({ v: S.pending });
    S.pending = [];
    S.sel = null;
  }
  draw();
}
function onMove(ev) {
  if (S.panning) {
    const p = S.panning;
    S.pan = [p.pan[0] + ev.clientX - p.x, p.pan[1] + ev.clientY - p.y];
    draw(); return;
  }
  if (!S.drag) return;
  const [x, y] = point(ev), v = S.doc.triangles[S.drag[0]].v[S.drag[1]];
  v.x = Math.min(Math.max(x, 0), S.doc.width); v.y = Math.min(Math.max(y, 0), S.doc.height);
  draw();
}
function applyAttr() {
  if (!S.sel) return;
  snapshot();
  const [t, k] = S.sel, tr = S.doc.triangles[t];
  const vs = k === null || k === undefined ? tr.v : [tr.v[k]];
  for (const v of vs) { v.c = rgb($("color").value); v.z = parseFloat($("depth").value) || 0; }
  draw();
}
function history(from, to) {
  if (!from.length) return;
  to.push(JSON.stringify(S.doc));
  setDoc(JSON.parse(from.pop()));
}

// ---- files --------------------------------------------------------------------------
async function refreshFiles() {
  const j = await api("GET", "/api/files");
  $("files").innerHTML = j.files.map((f) => "<option value=\"" + f.replace(/"/g, "&quot;") + "\">").join("");
}
async function load() {
  const j = await api("POST", "/api/open", { path: $("path").value, width: S.doc.width, height: S.doc.height });
  snapshot(); setDoc(j.scene); status("loaded " + $("path").value);
}
async function save() {
  const j = await api("POST", "/api/save", { path: $("path").value, scene: S.doc });
  status("saved " + j.path + " (" + j.triangles + " triangles, " + j.bytes + " bytes)");
  refreshFiles();
}
async function loadBuiltin() {
  const j = await api("POST", "/api/builtin", { spec: $("builtin").value, width: S.doc.width, height: S.doc.height });
  snapshot(); setDoc(j.scene); status("loaded " + $("builtin").value);
}
async function upload() {
  const f = $("upload").files[0];
  if (!f) return;
  const buf = await f.arrayBuffer();
  const q = "?name=" + encodeURIComponent(f.name) + "&width=" + S.doc.width + "&height=" + S.doc.height;
  const j = await api("POST", "/api/upload" + q, buf, true);
  snapshot(); setDoc(j.scene); status("loaded " + f.name);
}

// ---- render -------------------------------------------------------------------------
function renderParams() {
  const num = (id) => { const v = parseInt($(id).value, 10); return isNaN(v) ? null : v; };
  const flt = (id) => { const v = parseFloat($(id).value); return isNaN(v) ? null : v; };
  return {
    engine: $("engine").value, strategy: parseInt($("strategy").value, 10),
    width: num("r-w"), height: num("r-h"), projection: $("projection").value,
    shading: $("shading").value, lighting: $("lighting").value,
    material: { ka: flt("m-ka"), kd: flt("m-kd"), ks: flt("m-ks"), shininess: flt("m-shin") },
    ambient: $("lighting").value === "default" ? flt("ambient") : null,
    full_kernel: $("full-kernel").checked, host_setup: $("host-setup").checked,
    cell_planes: $("cell-planes").checked,
  };
}
async function render() {
  for (const k of ["image", "reference", "diff", "depth"]) $("img-" + k).removeAttribute("src");
  $("report").textContent = "";
  const j = await api("POST", "/api/render", { scene: S.doc, params: renderParams() });
  S.job = j.id; document.body.dataset.render = "running";
  poll(j.id);
}
async function poll(id) {
  const j = await api("GET", "/api/render/" + id);
  let p = j.state + ", " + j.cycles + " cycles";
  if (j.estimate_s !== null && j.estimate_s !== undefined)
    p = "estimate: " + j.estimate_cycles + " cycles, about " + j.estimate_s.toFixed(1) + " s on " + j.engine + "; " + p;
  if (j.message) p += " — " + j.message;
  $("progress").textContent = p;
  if (j.state === "running" || j.state === "estimating") { setTimeout(() => poll(id), 200); return; }
  if (j.state === "done") {
    let loaded = 0;
    for (const u of j.images) {
      const k = u.split("/").pop().replace(".png", ""), img = $("img-" + k);
      if (!img) continue;
      img.onload = () => { if (++loaded === j.images.length) document.body.dataset.render = "done"; };
      img.src = u;
      img.style.width = (img.naturalWidth || S.doc.width) * 4 + "px";
    }
    $("report").textContent = j.summary;
    status("render done");
  } else {
    document.body.dataset.render = j.state;
    status(j.message, j.state === "failed");
  }
}
async function cancel() {
  if (S.job !== null) await api("POST", "/api/render/" + S.job + "/cancel");
}
// Pixels of a shown image (for checks and scripts): [r, g, b, ...] row-major.
function imagePixels(id) {
  const img = $(id), c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d"); g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data, out = [];
  for (let i = 0; i < d.length; i += 4) out.push(d[i], d[i + 1], d[i + 2]);
  return { width: c.width, height: c.height, rgb: out };
}
window.studio = { S, imagePixels, setDoc, toScreen, fit };

// ---- array view ---------------------------------------------------------------------
function showArray(j) {
  S.array = j;
  $("a-head").textContent = j.name + " on " + j.engine + " — cycle " + j.cycle + (j.halted ? " (halted)" : "") +
    (j.stopped ? " — stopped: " + j.stopped : "") +
    " — pc " + j.risc.pc + ": " + j.risc.line +
    " — DMA " + (j.dma.busy ? j.dma.kind + " set " + j.dma.fb_set + ", " + j.dma.remaining + " left" : "idle") +
    (j.last_command.valid ? " — last command: " + j.last_command.text : "");
  document.body.dataset.cycle = j.cycle;
  const differ = (j.extra && j.extra.rtl_cells_differ) || [];
  $("a-div").hidden = !j.divergence;
  $("a-div").textContent = j.divergence ? j.divergence.text : "";
  document.body.dataset.divergence = j.divergence ? j.divergence.cycle : "";
  const g = $("grid");
  g.innerHTML = "";
  j.cells.forEach((c, i) => {
    const d = document.createElement("div");
    d.className = "cell" + (c.awake ? "" : " asleep") + (i === S.cellSel ? " sel" : "") +
      (differ.includes(i) ? " differ" : "");
    d.id = "cell-" + i;
    const r = c.regs.map((v) => v.toString(16).padStart(4, "0"));
    d.textContent = "rc " + (i >> 3) + "," + (i & 7) + (c.awake ? "" : " zz") + " t" + c.tag + "\n" +
      [0, 4, 8, 12].map((k) => r.slice(k, k + 4).join(" ")).join("\n") +
      "\nout " + c.out.toString(16) + (c.z ? " Z" : "") + (c.n ? " N" : "") + "\n" + c.ctx_text;
    d.onclick = () => { S.cellSel = i; showArray(S.array); };
    g.appendChild(d);
  });
  const c = j.cells[S.cellSel];
  $("a-cell").textContent = "cell " + S.cellSel + " (row " + (S.cellSel >> 3) + ", col " + (S.cellSel & 7) + ")\n" +
    c.regs.map((v, k) => "r" + k + " = " + v).join("\n") +
    "\nout = " + c.out + "\nZ " + c.z + " N " + c.n + " awake " + c.awake + " tag " + c.tag +
    "\nctx 0x" + c.ctx.toString(16).padStart(8, "0") + " (" + c.dir + "): " + c.ctx_text +
    "\nfba " + c.fba + " fbb " + c.fbb +
    "\n\nTinyRISC regs: " + j.risc.regs.join(" ");
  $("a-z").src = "/api/array/z.png?c=" + j.cycle;
  $("a-z").style.width = j.z.width * 3 + "px";
  $("a-fb").src = "/api/array/fb.png?c=" + j.cycle;
}
async function arrayStart(body) {
  showArray(await api("POST", "/api/array/start", body));
  status("array run started");
}
async function step(until, n) {
  showArray(await api("POST", "/api/array/step", { until, n }));
}

// ---- waves --------------------------------------------------------------------------
async function wavesNames() {
  const j = await api("POST", "/api/waves", { signals: [] });
  const keep = ["morpho.risc.pc", "morpho.cmd.valid", "morpho.dma.busy", "morpho.zbuf.w0_en"];
  $("w-signals").innerHTML = j.names.map((n) =>
    "<option" + (keep.includes(n) ? " selected" : "") + ">" + n + "</option>").join("");
}
async function showWaves() {
  const signals = [...$("w-signals").selectedOptions].map((o) => o.value);
  const from = parseInt($("w-from").value, 10) || 0, to = parseInt($("w-to").value, 10) || from + 64;
  const j = await api("POST", "/api/waves", { signals, from, to });
  const W = 900, L = 200, row = 22, span = Math.max(1, j.to - j.from);
  const x = (c) => L + (c - j.from) / span * (W - L);
  let svg = "<svg xmlns='http://www.w3.org/2000/svg' width='" + W + "' height='" + (row * j.signals.length + 20) + "'>";
  j.signals.forEach((s, i) => {
    const y = i * row + 4;
    svg += "<text x='2' y='" + (y + 12) + "'>" + s.name + "</text>";
    let val = s.initial, at = j.from;
    const seg = (a, b, v) => {
      if (s.width === 1) {
        const yy = v === "1" ? y + 2 : y + 16;
        svg += "<line x1='" + x(a) + "' x2='" + x(b) + "' y1='" + yy + "' y2='" + yy + "' stroke='#070'/>";
      } else {
        svg += "<rect x='" + x(a) + "' y='" + (y + 2) + "' width='" + Math.max(0, x(b) - x(a)) + "' height='14' fill='none' stroke='#036'/>";
        if (x(b) - x(a) > 18) svg += "<text x='" + (x(a) + 2) + "' y='" + (y + 13) + "'>" + v + "</text>";
      }
    };
    for (const [c, v] of s.changes) { seg(at, c, val); at = c; val = v; }
    seg(at, j.to + 1, val);
  });
  svg += "</svg>";
  $("waves").innerHTML = svg;
  document.body.dataset.waves = "shown";
}

// ---- wiring -------------------------------------------------------------------------
function showTab(name) {
  for (const p of document.querySelectorAll(".page")) p.classList.toggle("on", p.id === "page-" + name);
  for (const b of document.querySelectorAll(".tab")) b.classList.toggle("on", b.dataset.tab === name);
  if (name === "waves" && S.array) wavesNames().catch(() => {});
}
const guard = (f) => (...a) => f(...a).catch((e) => { if (e && e.message) status(e.message, true); });
function wire() {
  for (const b of document.querySelectorAll(".tab")) b.onclick = () => showTab(b.dataset.tab);
  const cv = $("canvas");
  cv.addEventListener("mousedown", onDown);
  window.addEventListener("mousemove", onMove);
  window.addEventListener("mouseup", () => { S.drag = null; S.panning = null; });
  cv.addEventListener("auxclick", (ev) => ev.preventDefault());
  cv.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    const r = cv.getBoundingClientRect();
    zoomBy(ev.deltaY < 0 ? 2 : 0.5, ev.clientX - r.left, ev.clientY - r.top);
  }, { passive: false });
  for (const id of ["v-color", "v-depth", "v-nx", "v-ny", "v-nz"]) $(id).addEventListener("change", applyVertex);
  $("v-face").onclick = faceNormal;
  $("fit").onclick = fit;
  $("color").addEventListener("input", applyAttr);
  $("depth").addEventListener("change", applyAttr);
  $("zoom-in").onclick = () => zoomBy(2);
  $("zoom-out").onclick = () => zoomBy(0.5);
  $("undo").onclick = () => history(S.undo, S.redo);
  $("redo").onclick = () => history(S.redo, S.undo);
  $("delete").onclick = () => {
    if (!S.sel) return;
    snapshot(); S.doc.triangles.splice(S.sel[0], 1); S.sel = null; draw();
  };
  $("clear").onclick = () => {
    snapshot();
    setDoc({ width: parseInt($("doc-w").value, 10) || 64, height: parseInt($("doc-h").value, 10) || 64, triangles: [] });
  };
  $("load").onclick = guard(load);
  $("save").onclick = guard(save);
  $("load-builtin").onclick = guard(loadBuiltin);
  $("upload").onchange = guard(upload);
  $("render").onclick = guard(render);
  $("cancel").onclick = guard(cancel);
  const aEngine = () => $("a-engine").value;
  $("a-start").onclick = guard(() => arrayStart({ scene: S.doc, params: { ...renderParams(), engine: aEngine() } }));
  $("a-start-image").onclick = guard(() => arrayStart({ image: $("a-image").value, params: { engine: aEngine() } }));
  $("a-step1").onclick = guard(() => step("cycles", 1));
  $("a-stepn").onclick = guard(() => step("cycles", parseInt($("a-n").value, 10) || 1));
  $("a-run-until").onclick = guard(() => step($("a-until").value, null));
  $("a-to").onclick = guard(() => step("to", parseInt($("a-cycle").value, 10) || 0));
  $("w-show").onclick = guard(showWaves);
}
async function init() {
  wire();
  showTab("editor");
  fit();
  const info = await api("GET", "/api/info");
  $("builtin").innerHTML = info.builtins.map((b) => "<option>" + b + "</option>").join("");
  $("engine").innerHTML = info.engines.map((e) => "<option>" + e + "</option>").join("");
  $("a-engine").innerHTML = info.engines.filter((e) => e !== "reference")
    .map((e) => "<option>" + e + "</option>").join("");
  await refreshFiles();
  document.body.dataset.ready = "1";
}
init().catch((e) => status(String(e), true));

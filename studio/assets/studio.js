// morpho studio page: the editor, render, array and waves views over the JSON API
// (docs/studio.md). No external scripts: everything here is served by the binary.
"use strict";
const $ = (id) => document.getElementById(id);
const S = {
  doc: { width: 64, height: 64, triangles: [] },
  pending: [], undo: [], redo: [], zoom: 4, sel: null, drag: null,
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
  draw();
}
function newVertex(x, y) {
  return { x, y, z: parseFloat($("depth").value) || 0, n: [0, 0, 1], c: rgb($("color").value) };
}
function point(ev) {
  const r = $("canvas").getBoundingClientRect();
  let x = (ev.clientX - r.left) / S.zoom, y = (ev.clientY - r.top) / S.zoom;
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
  cv.width = d.width * z; cv.height = d.height * z;
  const g = cv.getContext("2d");
  g.fillStyle = "#000"; g.fillRect(0, 0, cv.width, cv.height);
  if (z >= 4) {
    g.strokeStyle = "#1b1b1b"; g.lineWidth = 1; g.beginPath();
    for (let i = 0; i <= d.width; i++) { g.moveTo(i * z + 0.5, 0); g.lineTo(i * z + 0.5, cv.height); }
    for (let j = 0; j <= d.height; j++) { g.moveTo(0, j * z + 0.5); g.lineTo(cv.width, j * z + 0.5); }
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
  g.fillStyle = "#0ff";
  for (const v of S.pending) g.fillRect(v.x * z - 3, v.y * z - 3, 6, 6);
  $("tri-count").textContent = d.triangles.length;
  $("pending").textContent = S.pending.length;
  showSelection();
}
function avgZ(t) { return (t.v[0].z + t.v[1].z + t.v[2].z) / 3; }
function showSelection() {
  const el = $("selection");
  if (!S.sel) { el.textContent = "nothing selected"; return; }
  const [t, k] = S.sel, tr = S.doc.triangles[t];
  if (!tr) { S.sel = null; el.textContent = "nothing selected"; return; }
  el.textContent = "triangle " + t + (k !== undefined && k !== null ? ", vertex " + k : "") + ": " +
    tr.v.map((v) => "(" + v.x + ", " + v.y + ", z " + v.z + ")").join(" ");
}
function onDown(ev) {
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
  return {
    engine: $("engine").value, strategy: parseInt($("strategy").value, 10),
    width: num("r-w"), height: num("r-h"), projection: $("projection").value,
    shading: $("shading").value, lighting: $("lighting").value,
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
window.studio = { S, imagePixels, setDoc };

// ---- array view ---------------------------------------------------------------------
function showArray(j) {
  S.array = j;
  $("a-head").textContent = j.name + " — cycle " + j.cycle + (j.halted ? " (halted)" : "") +
    (j.stopped ? " — stopped: " + j.stopped : "") +
    " — pc " + j.risc.pc + ": " + j.risc.line +
    " — DMA " + (j.dma.busy ? j.dma.kind + " set " + j.dma.fb_set + ", " + j.dma.remaining + " left" : "idle") +
    (j.last_command.valid ? " — last command: " + j.last_command.text : "");
  document.body.dataset.cycle = j.cycle;
  const g = $("grid");
  g.innerHTML = "";
  j.cells.forEach((c, i) => {
    const d = document.createElement("div");
    d.className = "cell" + (c.awake ? "" : " asleep") + (i === S.cellSel ? " sel" : "");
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
  window.addEventListener("mouseup", () => { S.drag = null; });
  $("color").addEventListener("input", applyAttr);
  $("depth").addEventListener("change", applyAttr);
  $("zoom-in").onclick = () => { S.zoom = Math.min(32, S.zoom * 2); draw(); };
  $("zoom-out").onclick = () => { S.zoom = Math.max(1, S.zoom / 2); draw(); };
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
  $("a-start").onclick = guard(() => arrayStart({ scene: S.doc, params: renderParams() }));
  $("a-start-image").onclick = guard(() => arrayStart({ image: $("a-image").value }));
  $("a-step1").onclick = guard(() => step("cycles", 1));
  $("a-stepn").onclick = guard(() => step("cycles", parseInt($("a-n").value, 10) || 1));
  $("a-run-until").onclick = guard(() => step($("a-until").value, null));
  $("a-to").onclick = guard(() => step("to", parseInt($("a-cycle").value, 10) || 0));
  $("w-show").onclick = guard(showWaves);
}
async function init() {
  wire();
  showTab("editor");
  draw();
  const info = await api("GET", "/api/info");
  $("builtin").innerHTML = info.builtins.map((b) => "<option>" + b + "</option>").join("");
  $("engine").innerHTML = info.engines.map((e) => "<option>" + e + "</option>").join("");
  await refreshFiles();
  document.body.dataset.ready = "1";
}
init().catch((e) => status(String(e), true));

// The designer: a spec editor (TOML text and form controls kept in step),
// redesigned on every edit, with the curve, certificate, impulses, branches
// and the firmware outputs exactly as the command line prints them.

import { api, apiEvents, $, el, status, describe, copy, download, tabs } from "./common.js";
import { drawFigure } from "./chart.js";

const editor = $("spec");
const gutter = $("gutter");
const form = $("form");

/** Output tabs: format key, label, download name. */
const TABS = [
  ["rrf", "RRF 3.6", "shaper.g"], ["rrf35", "RRF 3.4/3.5", "shaper.g"],
  ["klipper", "Klipper mainline", "printer.cfg"], ["klipper-fork", "Klipper fork", "printer.cfg"],
  ["marlin", "Marlin", "marlin.gcode"], ["c", "C header", "shaper.h"],
  ["table", "table", "shaper.txt"], ["json", "JSON", "shaper.json"],
  ["toml", "TOML", "shaper.toml"], ["csv", "CSV", "shaper.csv"],
];
const OVERLAYS = ["", "zv", "zvd", "zvdd", "zvddd", "mzv", "ei", "ei2", "ei3",
  "klipper:zv", "klipper:mzv", "klipper:zvd", "klipper:ei", "klipper:2hump_ei", "klipper:3hump_ei",
  "rrf:zvd", "rrf:zvdd", "rrf:zvddd", "rrf:mzv", "rrf:ei2", "rrf:ei3", "marlin:zv"];

let shown = null;          // the last good designer response
let tab = "rrf";
let inflight = false;
let pending = false;
let editedAt = 0;          // performance.now() of the latest edit not yet drawn
let drawnText = null;      // the spec text of what is on screen
let branchesFor = null;    // the spec text the branch list was asked for
let editQueue = Promise.resolve();
let branchesAbort = null;  // the branch list in flight, dropped by the next edit
let branchesTimer = 0;
let answered = "";         // the state of the editor's text once answered

// ---------------------------------------------------------------- editor

function lines(text) { return text.split("\n").length; }

function updateGutter(errorLine) {
  const n = lines(editor.value);
  if (gutter.childElementCount !== n || errorLine !== undefined) {
    gutter.replaceChildren(...Array.from({ length: n }, (_, i) =>
      el("div", { class: i + 1 === errorLine ? "error-line" : null, "data-line": String(i + 1), text: String(i + 1) })));
  }
  gutter.scrollTop = editor.scrollTop;
}

function markError(error) {
  const box = $("spec-error");
  box.hidden = false;
  // The message starts with the location (`spec.toml:9:11:`) when it has one.
  const where = error.line && !String(error.message).startsWith(`${error.file}:${error.line}:`)
    ? `${error.file}:${error.line}:${error.column}: ` : "";
  box.textContent = `${where}${describe(error)}`;
  box.dataset.line = error.line || "";
  box.dataset.column = error.column || "";
  updateGutter(error.line || 0);
}

/** Puts the editor's caret at the marked error (a click or Enter on the message). */
function goToError() {
  const box = $("spec-error");
  const line = Number(box.dataset.line), column = Number(box.dataset.column);
  if (!line) return;
  const lines = editor.value.split("\n");
  let offset = 0;
  for (let i = 0; i < line - 1 && i < lines.length; i++) offset += lines[i].length + 1;
  // Columns count characters; the textarea counts UTF-16 units.
  const text = Array.from(lines[line - 1] || "").slice(0, Math.max(0, column - 1)).join("");
  offset += text.length;
  editor.focus();
  editor.setSelectionRange(offset, offset);
}

function clearError() {
  const box = $("spec-error");
  box.hidden = true;
  box.textContent = "";
  delete box.dataset.line;
  updateGutter(0);
}

function setStale(stale) {
  $("stale").hidden = !stale;
  $("result").classList.toggle("stale", stale);
}

// ---------------------------------------------------------------- URL fragment

function toBase64Url(bytes) {
  let s = "";
  for (const b of bytes) s += String.fromCharCode(b);
  return btoa(s).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function fromBase64Url(text) {
  const s = atob(text.replace(/-/g, "+").replace(/_/g, "/"));
  return Uint8Array.from(s, (c) => c.charCodeAt(0));
}

async function pipe(bytes, stream) {
  const out = new Blob([bytes]).stream().pipeThrough(stream);
  return new Uint8Array(await new Response(out).arrayBuffer());
}

async function encodeSpec(text) {
  const raw = new TextEncoder().encode(text);
  if (typeof CompressionStream === "undefined") return `raw=${toBase64Url(raw)}`;
  return `spec=${toBase64Url(await pipe(raw, new CompressionStream("deflate-raw")))}`;
}

async function decodeFragment() {
  const hash = location.hash.slice(1);
  try {
    if (hash.startsWith("spec=")) {
      const bytes = await pipe(fromBase64Url(hash.slice(5)), new DecompressionStream("deflate-raw"));
      return new TextDecoder().decode(bytes);
    }
    if (hash.startsWith("raw=")) return new TextDecoder().decode(fromBase64Url(hash.slice(4)));
  } catch {
    status("the link's spec could not be read; showing the example");
  }
  return null;
}

/** Puts `text` in the URL fragment (once per design, so no timer is needed). */
async function saveFragment(text) {
  const hash = `#${await encodeSpec(text)}`;
  if (location.hash !== hash) history.replaceState(null, "", hash);
}

// ---------------------------------------------------------------- design

/** An edit happened: redesign now, or as soon as the design in flight returns. */
function edited() {
  editedAt = performance.now();
  // What is on screen is not this text's design until its answer is drawn.
  document.body.dataset.state = "running";
  // A branch search for an older text would compete with this design.
  clearTimeout(branchesTimer);
  if (branchesAbort) { branchesAbort.abort(); branchesAbort = null; branchesFor = null; }
  updateGutter();
  if (inflight) { pending = true; return; }
  redesign();
}

/** A long design's progress on the status line. */
function progressed(p) {
  if (p.stage === "seed") status(`designing… seed ${p.tried} of ${p.total}`);
  else if (p.stage === "grid") status(`designing… a grid of ${p.points} points${p.peak === null ? "" : `, peak ${(100 * p.peak).toFixed(1)} % of the limit`}`);
  else if (p.stage === "certifying") status("certifying…");
}

async function redesign() {
  inflight = true;
  pending = false;
  const text = editor.value;
  const since = editedAt;
  const query = new URLSearchParams({ axis: $("axis").value });
  if ($("overlay").value) query.set("compare", $("overlay").value);
  status("designing…");
  let r;
  try {
    r = await apiEvents(`/api/designer?${query}`, { body: text, type: "application/toml", onProgress: progressed });
  } catch (e) {
    r = { status: 0, body: { code: "network", message: String(e), hint: "is the server running?" } };
  }
  // The answer's share of the latency (request, design, response, JSON).
  performance.measure("edit-to-answer", { start: since, end: performance.now() });
  inflight = false;
  let state = "error";
  if (r.status === 200) {
    clearError();
    setStale(false);
    shown = r.body;
    drawnText = text;
    render(r.body, since);
    const passed = r.body.passed;
    state = passed ? "passed" : "failed";
    status(passed ? "certified" : "designed, but the certificate FAILED");
  } else {
    setStale(shown !== null);
    if (r.body && r.body.line) markError(r.body);
    else {
      const box = $("spec-error");
      box.hidden = false;
      box.textContent = describe(r.body);
      updateGutter(0);
    }
    status(`HTTP ${r.status}: ${r.body && r.body.code ? r.body.code : "error"}`);
  }
  if (pending) { redesign(); return; }
  // The link carries the text just answered; the state is this text's once
  // the link holds it, unless a newer edit has started meanwhile.
  await saveFragment(text);
  if (!inflight && editor.value === text) document.body.dataset.state = answered = state;
}

function render(body, since) {
  drawFigure($("chart"), body.figure, {
    legend: $("legend"),
    height: 340,
    onHover: (x, values) => {
      const ratio = body.design.frequency ? ` (ratio ${(x / body.design.frequency).toFixed(3)})` : "";
      const parts = values.filter((v) => v.y !== null).map((v) => `${v.label}: ${v.y.toFixed(3)} %`);
      $("readout").textContent = `f = ${x.toFixed(2)} Hz${ratio}  ${parts.join("  ·  ")}`;
    },
    onDraw: () => {
      if (since === null) return;
      const now = performance.now();
      performance.measure("edit-to-curve", { start: since, end: now });
      since = null;
    },
  });
  const table = body.outputs.table.text || "";
  const at = table.indexOf("certificate:");
  $("certificate").textContent = at >= 0 ? table.slice(at) : table;
  const verdict = $("verdict");
  verdict.textContent = body.passed ? "PASSED" : "FAILED";
  verdict.className = `badge ${body.passed ? "passed" : "failed"}`;
  const f0 = body.design.frequency;
  $("impulses").replaceChildren(
    el("tr", {}, el("th", { text: "#" }), el("th", { text: "time [s]" }), el("th", { text: "time [T]" }), el("th", { text: "amplitude" })),
    ...body.design.impulses.map((p, i) => el("tr", {},
      el("td", { text: String(i + 1) }), el("td", { text: p.time.toFixed(9) }),
      el("td", { text: (p.time * f0).toFixed(6) }), el("td", { text: p.amplitude.toFixed(9) }))));
  showOutput();
  if (!form.contains(document.activeElement)) renderForm(body.form);
  // The branch list after a pause in the editing: its search would compete
  // with the designs of further edits.
  clearTimeout(branchesTimer);
  branchesTimer = setTimeout(() => listBranches(body.exact), 400);
}

let mainlineFor = null;     // the spec text whose mainline comparison is shown

async function showOutput() {
  if (!shown) return;
  if (tab === "klipper" && !shown.outputs[tab]) {
    // Asked when shown: it designs every mainline family against the spec.
    const text = drawnText, query = new URLSearchParams({ format: tab, axis: $("axis").value });
    if (mainlineFor === text) return;
    mainlineFor = text;
    $("output").textContent = "comparing with mainline Klipper's families…";
    const r = await api(`/api/design?${query}`, { body: text, type: "application/toml" });
    if (drawnText !== text) { mainlineFor = null; return; }
    shown.outputs[tab] = r.status === 200 ? { text: r.body } : { error: r.body };
    mainlineFor = null;
    if (tab !== "klipper") return;
  }
  const out = shown.outputs[tab];
  $("output").textContent = out.text !== undefined ? out.text : describe(out.error);
  $("output").dataset.format = tab;
}

async function listBranches(exact) {
  const box = $("branches-box");
  if (!exact) { box.hidden = true; return; }
  const text = drawnText;
  if (branchesFor === text) return;
  branchesFor = text;
  branchesAbort = new AbortController();
  let r;
  try {
    r = await api("/api/design?branches=true&format=json", { body: text, type: "application/toml", signal: branchesAbort.signal });
  } catch {
    return;
  }
  branchesAbort = null;
  if (branchesFor !== text) return;
  const list = r.status === 200 ? r.body.branches : [];
  if (!list || list.length < 2) { box.hidden = true; return; }
  box.hidden = false;
  const keys = Object.keys(list[0]).filter((k) => typeof list[0][k] !== "object");
  $("branches").replaceChildren(el("table", {},
    el("tr", {}, ...keys.map((k) => el("th", { text: k }))),
    ...list.map((b) => el("tr", {}, ...keys.map((k) => el("td", {
      text: typeof b[k] === "number" ? Number(b[k].toPrecision(6)).toString() : String(b[k]),
    }))))));
}

// ---------------------------------------------------------------- form

/** Sends form changes through the server (comments and order kept), then redesigns. */
function change(changes) {
  document.body.dataset.state = "running";
  editQueue = editQueue.then(async () => {
    const r = await api("/api/spec/edit", { body: JSON.stringify({ text: editor.value, changes }), type: "application/json" });
    if (r.status !== 200) {
      // The text is unchanged, and so is its design's state.
      status(describe(r.body));
      if (!inflight && !pending) document.body.dataset.state = answered;
      return;
    }
    editor.value = r.body.text;
    edited();
  });
}

function numberInput(label, value, path, attrs = {}) {
  const input = el("input", { type: "number", step: "any", value: value ?? "", "aria-label": label, ...attrs });
  input.addEventListener("input", () => {
    if (input.value === "" || !Number.isFinite(Number(input.value))) return;
    change([{ path, value: Number(input.value) }]);
  });
  return el("label", {}, label, input);
}

function rangeInputs(label, value, path) {
  const [lo, hi] = Array.isArray(value) ? value : ["", ""];
  const a = el("input", { type: "number", step: "any", value: lo, "aria-label": `${label} from` });
  const b = el("input", { type: "number", step: "any", value: hi, "aria-label": `${label} to` });
  const send = () => {
    if (a.value === "" || b.value === "") return;
    change([{ path, value: [Number(a.value), Number(b.value)] }]);
  };
  a.addEventListener("input", send);
  b.addEventListener("input", send);
  return el("label", {}, label, a, "to", b);
}

function selectInput(label, value, options, onChange) {
  const s = el("select", { "aria-label": label },
    ...options.map(([v, text]) => el("option", { value: v, selected: v === value, text })));
  s.addEventListener("change", () => onChange(s.value));
  return el("label", {}, label, s);
}

function button(text, onclick, label) {
  return el("button", { type: "button", "aria-label": label || text, onclick }, text);
}

function renderForm(spec) {
  if (!spec) return;
  const modes = spec.mode || [];
  const curve = spec.curve;
  const bands = spec.band || [];
  const parts = [];

  parts.push(el("fieldset", {}, el("legend", { text: "Modes" }),
    ...modes.map((m, i) => el("div", { class: "row" },
      numberInput(`f${i} Hz`, m.frequency, ["mode", i, "frequency"], { min: "0" }),
      numberInput("damping", m.damping ?? 0, ["mode", i, "damping"], { min: "0", max: "0.99", step: "0.01" }),
      modes.length > 1 ? button("−", () => change([{ path: ["mode", i], remove: true }]), `remove mode ${i}`) : "")),
    button("+ mode", () => change([{ path: ["mode"], append: { frequency: 2 * (modes[0]?.frequency || 50), damping: 0.02 } }]), "add a mode")));

  const kind = !curve ? "none" : curve.derivatives !== undefined ? "derivatives" : curve.humps !== undefined ? "humps" : "skewed";
  const curveBox = [el("legend", { text: "Curve" }),
    el("div", { class: "row" }, selectInput("form", kind,
      [["none", "none (bands only)"], ["humps", "EI humps"], ["derivatives", "ZV derivatives"], ...(kind === "skewed" ? [["skewed", "skewed (edit in TOML)"]] : [])],
      (v) => {
        if (v === "humps") change([{ path: ["curve", "derivatives"], value: null }, { path: ["curve", "humps"], value: 2 }, { path: ["curve", "limit"], value: 0.05 }]);
        if (v === "derivatives") change([{ path: ["curve", "humps"], value: null }, { path: ["curve", "limit"], value: null }, { path: ["curve", "derivatives"], value: 1 }]);
        if (v === "none") change([{ path: ["curve"], value: null }]);
      }))];
  if (kind === "humps") curveBox.push(el("div", { class: "row" },
    numberInput("humps", curve.humps, ["curve", "humps"], { min: "1", max: "16", step: "1" }),
    numberInput("limit", curve.limit, ["curve", "limit"], { min: "0", max: "1", step: "0.005" })));
  if (kind === "derivatives") curveBox.push(el("div", { class: "row" },
    numberInput("derivatives", curve.derivatives, ["curve", "derivatives"], { min: "0", max: "9", step: "1" })));
  if (curve) {
    const zeros = curve.zero || [];
    zeros.forEach((z, i) => {
      const key = z.frequency !== undefined ? "frequency" : "ratio";
      curveBox.push(el("div", { class: "row" },
        numberInput(`zero ${i + 1} ${key === "frequency" ? "Hz" : "ratio"}`, z[key], ["curve", "zero", i, key]),
        numberInput("damping", z.damping ?? "", ["curve", "zero", i, "damping"], { min: "0", step: "0.01" }),
        button("−", () => change([{ path: ["curve", "zero", i], remove: true }]), `remove zero ${i + 1}`)));
    });
    curveBox.push(button("+ zero", () => change([{ path: ["curve", "zero"], append: { ratio: 3.0 } }]), "add an extra zero"));
  }
  parts.push(el("fieldset", {}, ...curveBox));

  parts.push(el("fieldset", {}, el("legend", { text: "Bands" }),
    ...bands.map((b, i) => {
      const key = b.frequency !== undefined ? "frequency" : "ratio";
      return el("div", { class: "row" },
        rangeInputs(key === "frequency" ? "Hz" : "ratio", b[key], ["band", i, key]),
        rangeInputs("damping", b.damping, ["band", i, "damping"]),
        numberInput("limit", b.limit, ["band", i, "limit"], { min: "0", max: "1", step: "0.005" }),
        button("−", () => change([{ path: ["band", i], remove: true }]), `remove band ${i + 1}`));
    }),
    button("+ band", () => change([{ path: ["band"], append: { ratio: [0.8, 1.2], limit: 0.05 } }]), "add a band")));

  const amplitudes = spec.shaper?.amplitudes;
  const amp = typeof amplitudes === "object" ? "bounded" : amplitudes || "positive";
  const objective = spec.objective || {};
  parts.push(el("fieldset", {}, el("legend", { text: "Amplitudes and objective" }),
    el("div", { class: "row" },
      selectInput("amplitudes", amp, [["positive", "positive"], ["free", "free"], ["unity", "unity"], ...(amp === "bounded" ? [["bounded", "bounded (edit in TOML)"]] : [])],
        (v) => v !== "bounded" && change([{ path: ["shaper", "amplitudes"], value: v }])),
      bands.length ? selectInput("minimize", objective.minimize || "duration", [["duration", "duration"], ["peak", "peak"]],
        (v) => change([{ path: ["objective", "minimize"], value: v }, ...(v === "peak" && objective.duration === undefined ? [{ path: ["objective", "duration"], value: 1.5 }] : []), ...(v === "duration" ? [{ path: ["objective", "duration"], value: null }] : [])])) : "",
      curve ? selectInput("prefer", objective.prefer || "duration", [["duration", "duration"], ["insensitivity", "insensitivity"]],
        (v) => change([{ path: ["objective", "prefer"], value: v }])) : "")));
  form.replaceChildren(...parts);
}

// ---------------------------------------------------------------- start

async function start() {
  const specs = await (await fetch("/assets/specs.json")).json();
  const names = Object.keys(specs);
  $("example").replaceChildren(el("option", { value: "", text: "—" }),
    ...names.map((n) => el("option", { value: n, text: n })));
  $("example").addEventListener("change", () => {
    const name = $("example").value;
    if (!name) return;
    editor.value = specs[name];
    edited();
  });
  $("overlay").replaceChildren(...OVERLAYS.map((n) => el("option", { value: n, text: n || "none" })));
  $("overlay").addEventListener("change", edited);
  $("axis").addEventListener("change", edited);
  const t = tabs($("tabs"), TABS.map((x) => x[0]), TABS.map((x) => x[1]), (key) => { tab = key; showOutput(); });
  t.select(tab);
  $("copy").addEventListener("click", async () => {
    const done = await copy($("output").textContent);
    $("copied").textContent = done ? "copied" : "could not copy";
  });
  $("download").addEventListener("click", () => {
    const name = TABS.find((x) => x[0] === tab)[2];
    download(name, $("output").textContent);
  });
  $("share").addEventListener("click", async () => {
    await saveFragment(editor.value);
    const done = await copy(location.href);
    status(done ? "link copied" : location.href);
  });
  editor.addEventListener("input", edited);
  $("spec-error").addEventListener("click", goToError);
  $("spec-error").addEventListener("keydown", (e) => { if (e.key === "Enter") goToError(); });
  editor.addEventListener("scroll", () => { gutter.scrollTop = editor.scrollTop; });
  const linked = await decodeFragment();
  editor.value = linked ?? specs["two-hump-ei"];
  if (!linked) $("example").value = "two-hump-ei";
  edited();
}

start();

// The tuner: recordings or spectra in, progress while it runs, and a view
// per result (each axis's, then the shared shaper's): the spectrum with its
// peaks, the candidates, and the Pareto front (with its zoomed low end),
// whose points show their curve over the spectrum and their configuration
// lines when chosen. Every result's recommendation and every warning stay
// on the left.

import { $, el, status, describe, copy, download, readEvents, tabs } from "./common.js";
import { drawFigure } from "./chart.js";

let files = [];
let page = null;
let current = null;
let controller = null;

function setFiles(list) {
  files = Array.from(list);
  $("file-list").replaceChildren(...files.map((f) => el("li", { text: `${f.name} (${(f.size / 1024).toFixed(0)} KiB)` })));
}

function percent(v) { return (100 * v).toFixed(2); }

function hz(c) { return c.frequency_hz == null ? "" : ` ${c.frequency_hz.toFixed(2)} Hz`; }

/** A view's title: `axis x`, `shared`. */
function title(key) { return key === "shared" ? "shared" : key === "unknown" ? "axis not known" : `axis ${key}`; }

/** A view's JSON object (`R` of docs/tune.md): the whole answer for one axis. */
function resultOf(key) {
  const r = page.result;
  if (!r.axes) return r;
  return key === "shared" ? r.shared : r.axes[key];
}

/** The candidate a view configures (its recommendation), or null. */
function configured(view) {
  return view.configured ? view[view.configured.kind][view.configured.index] : null;
}

function row(c, onChoose, label) {
  return el("tr", { "data-name": c.name },
    el("td", {}, el("button", { type: "button", onclick: onChoose, "aria-label": label }, c.name)),
    el("td", { text: c.frequency_hz == null ? "-" : c.frequency_hz.toFixed(1) }),
    el("td", { text: percent(c.vibrations) }),
    el("td", { text: c.smoothing_mm.toFixed(4) }));
}

function header() {
  return el("tr", {}, el("th", { text: "shaper" }), el("th", { text: "freq Hz" }), el("th", { text: "vibr %" }), el("th", { text: "smooth mm" }));
}

/** Shows configuration lines (or why there are none) for `label`. */
function showConfig(label, text, point) {
  $("config-for").textContent = `(${label})`;
  $("config").textContent = text;
  $("config").dataset.point = point;
  $("config").dataset.view = current.key;
}

/** The whole paste: every axis's configured shaper in one section. */
function showPaste() {
  const many = page.views.length > 1;
  showConfig(many ? "every axis" : "the recommendation", page.config != null ? page.config : page.config_problem, "paste");
  $("config").dataset.view = "";
}

/** Draws a candidate's or Pareto point's curve over the current view's spectrum; shows its lines too when `lines`. */
function choose(kind, index, lines = true) {
  const view = current;
  const c = view[kind][index];
  const name = kind === "pareto" ? `Pareto point ${index + 1}` : c.name;
  const text = c.config.text !== undefined ? c.config.text : c.config.error.message;
  if (lines) showConfig(page.views.length > 1 ? `${title(view.key)}: ${name}` : name, text, `${kind}:${index}`);
  for (const t of ["candidates", "pareto"]) {
    Array.from($(t).querySelectorAll("tr")).forEach((tr, i) => tr.classList.toggle("chosen", t === kind && i - 1 === index));
  }
  const fig = structuredClone(view.figures[0]);
  fig.series.push({ label: `${c.name}${kind === "pareto" ? ` #${index + 1}` : ""}: V(f)`, points: c.curve, style: "solid", color: "#0072b2", axis: "right" });
  if (c.shaped.length) fig.series.push({ label: `after it (V · psd${view.key === "shared" ? ` of ${view.shaped_of}` : ""})`, points: c.shaped, style: "solid", color: "#e69f00", axis: "left" });
  drawFigure($("chart-spectrum"), fig, { legend: $("legend-spectrum"), height: 380 });
}

/** With firmware `all`: what each firmware gets of the view's result, as the command line's table says it; a shaper's button shows it. */
function firmwares(view) {
  const gets = resultOf(view.key).recommendations || [];
  $("firmwares").hidden = page.firmware !== "all" || !gets.length;
  if ($("firmwares").hidden) return;
  const pct = (v) => `${(100 * v).toFixed(0)} %`;
  $("firmwares").replaceChildren(
    el("caption", { text: "what each firmware gets" }),
    el("tr", {}, el("th", { text: "firmware" }), el("th", { text: "shaper" }), el("th", { text: "against the fixed pick" })),
    ...gets.map((g) => el("tr", { "data-firmware": g.firmware },
      el("td", { text: g.firmware }),
      el("td", {}, el("button", { type: "button", "aria-label": `show ${g.firmware}'s shaper`, onclick: () => choose("candidates", g.candidate_index) }, g.candidate)),
      el("td", { text: g.dominates ? `beats the fixed pick: ${pct(g.vibrations_centroid_ratio)} of its V_c, ${pct(g.smoothing_ratio)} of its smoothing` : "nothing it runs beats the fixed pick by the rule" }))));
}

/** Shows the view `key`: its panels and tables, its recommendation drawn. */
function showView(key) {
  const view = page.views.find((v) => v.key === key) || page.views[0];
  current = view;
  $("view").setAttribute("aria-label", title(view.key));
  $("view").dataset.view = view.key;
  const shared = resultOf(view.key).per_axis;
  $("per-axis").hidden = !shared;
  if (shared) {
    $("per-axis").textContent = "the one shaper on each axis: " + Object.entries(shared)
      .map(([a, m]) => `${a} ${percent(m.vibrations)} % vibrations, ${m.smoothing_mm.toFixed(4)} mm smoothing`).join("; ");
  }
  firmwares(view);
  $("candidates").replaceChildren(header(), ...view.candidates.map((c, i) => row(c, () => choose("candidates", i), `show ${c.name}`)));
  $("pareto").replaceChildren(header(), ...view.pareto.map((c, i) => row(c, () => choose("pareto", i), `show Pareto point ${i + 1}`)));
  const zoom = view.figures[2];
  // The front's own markers are the unlabelled circles, one per point in order.
  const front = {
    clickable: (m) => m.label === "" && m.points.length === view.pareto.length,
    onClick: (p) => choose("pareto", p.index),
  };
  drawFigure($("chart-pareto"), view.figures[1], { ...front, legend: $("legend-pareto"), height: zoom ? 190 : 380 });
  $("zoom-box").hidden = !zoom;
  if (zoom) drawFigure($("chart-zoom"), zoom, { ...front, height: 190 });
  const k = view.configured || { kind: "candidates", index: 0 };
  if (view[k.kind].length) choose(k.kind, k.index, false);
}

function summary() {
  const many = page.views.length > 1;
  $("recommendations").replaceChildren(...page.views.map((v) => {
    const r = resultOf(v.key);
    const c = configured(v);
    return el("tr", { "data-view": v.key },
      el("th", { scope: "row", text: many ? title(v.key) : "recommended" }),
      el("td", {}, el("span", { class: "rec big", text: r.recommended }), el("span", { text: c ? hz(c) : "" }),
        el("div", { class: "fixed", text: `fixed pick: ${r.fixed_pick.name} at ${r.fixed_pick.frequency_hz.toFixed(1)} Hz` })));
  }));
  $("summary").hidden = false;
}

function render(body) {
  page = body;
  summary();
  $("warnings").replaceChildren(...body.warnings.map((w) => el("li", { text: `warning: ${w}` })));
  $("table").textContent = body.table;
  const keys = body.views.map((v) => v.key);
  $("views").hidden = keys.length < 2;
  $("paste").hidden = keys.length < 2;
  tabs($("views"), keys, keys.map(title), showView);
  showView(keys[0]);
  showPaste();
  document.body.dataset.state = "tuned";
}

/** The progress bar over the tune's stages, as the command line weighs them; a tune of two axes runs them once per result. */
function progress(p, state) {
  if (p.stage === "fixed" && p.fraction === 0 && state.seen) state.part += 1;
  state.seen = true;
  const done = p.stage === "fixed" ? 0.05 * p.fraction : p.stage === "mainline" ? 0.05 + 0.1 * p.fraction : 0.15 + 0.85 * p.fraction;
  const words = { fixed: "fixed families", mainline: "mainline families", custom: "custom design" }[p.stage] || p.stage;
  $("progress").value = done;
  status(`${state.part > 1 ? `result ${state.part}: ` : ""}${words} ${(100 * done).toFixed(0)} %`);
}

async function run() {
  if (!files.length) { status("choose a file first"); return; }
  const form = new FormData();
  for (const f of files) form.append("file", f, f.name);
  form.append("firmware", $("firmware").value);
  if ($("psd").value) form.append("psd", $("psd").value);
  if ($("axis").value) form.append("axis", $("axis").value);
  form.append("drift", $("drift").value);
  if ($("shared").checked) form.append("shared", "true");
  $("error").hidden = true;
  $("progress").value = 0;
  $("progress").dataset.events = "0";
  $("run").disabled = true;
  $("cancel").disabled = false;
  document.body.dataset.state = "running";
  performance.mark("tune-start");
  const started = performance.now();
  status("uploading…");
  controller = new AbortController();
  const state = { part: 1, seen: false };
  try {
    const response = await fetch("/api/tuner", { method: "POST", body: form, headers: { Accept: "text/event-stream" }, signal: controller.signal });
    if (!response.ok) {
      const text = await response.text();
      let e; try { e = JSON.parse(text); } catch { e = { code: `HTTP ${response.status}`, message: text }; }
      throw e;
    }
    await readEvents(response, (name, data) => {
      if (name === "progress") {
        $("progress").dataset.events = String(Number($("progress").dataset.events || 0) + 1);
        progress(JSON.parse(data), state);
      } else if (name === "result") {
        performance.measure("tune-to-answer", { start: started, end: performance.now() });
        $("progress").value = 1;
        render(JSON.parse(data));
        performance.measure("tune-to-result", { start: started, end: performance.now() });
        status("tuned");
      } else if (name === "error") {
        throw JSON.parse(data);
      }
    });
  } catch (e) {
    if (e && e.name === "AbortError") status("cancelled");
    else {
      $("error").hidden = false;
      $("error").textContent = describe(e);
      status("failed");
      document.body.dataset.state = "error";
    }
  } finally {
    $("run").disabled = false;
    $("cancel").disabled = true;
  }
}

$("files").addEventListener("change", () => setFiles($("files").files));
const drop = $("drop");
drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
drop.addEventListener("dragleave", () => drop.classList.remove("over"));
drop.addEventListener("drop", (e) => { e.preventDefault(); drop.classList.remove("over"); setFiles(e.dataTransfer.files); });
$("run").addEventListener("click", run);
$("cancel").addEventListener("click", () => controller && controller.abort());
$("paste").addEventListener("click", showPaste);
$("copy").addEventListener("click", async () => { $("copied").textContent = (await copy($("config").textContent)) ? "copied" : "could not copy"; });
$("download").addEventListener("click", () => download(!page || page.firmware.startsWith("klipper") ? "printer.cfg" : page.firmware === "marlin" ? "shaper.gcode" : "shaper.g", $("config").textContent));

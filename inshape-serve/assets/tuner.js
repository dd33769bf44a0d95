// The tuner: recordings or spectra in, progress while it runs, the spectrum
// with its peaks, the candidates, and the Pareto front, whose points show
// their curve over the spectrum and their configuration lines when chosen.

import { $, el, status, describe, copy, download, readEvents } from "./common.js";
import { drawFigure } from "./chart.js";

let files = [];
let page = null;
let chosen = null;
let controller = null;

function setFiles(list) {
  files = Array.from(list);
  $("file-list").replaceChildren(...files.map((f) => el("li", { text: `${f.name} (${(f.size / 1024).toFixed(0)} KiB)` })));
}

function percent(v) { return (100 * v).toFixed(2); }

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

/** Shows one candidate's or Pareto point's lines and curve. */
function choose(kind, index) {
  const c = page[kind][index];
  chosen = { kind, index };
  $("config-for").textContent = `(${kind === "pareto" ? `Pareto point ${index + 1}` : c.name})`;
  $("config").textContent = c.config.text !== undefined ? c.config.text : describe(c.config.error);
  $("config").dataset.point = `${kind}:${index}`;
  for (const t of ["candidates", "pareto"]) {
    Array.from($(t).querySelectorAll("tr")).forEach((tr, i) => tr.classList.toggle("chosen", t === kind && i - 1 === index));
  }
  const fig = structuredClone(page.figures[0]);
  fig.series.push({ label: `${c.name}${kind === "pareto" ? ` #${index + 1}` : ""}: V(f)`, points: c.curve, style: "solid", color: "#0072b2", axis: "right" });
  if (c.shaped.length) fig.series.push({ label: "after it (V · psd)", points: c.shaped, style: "solid", color: "#e69f00", axis: "left" });
  drawFigure($("chart-spectrum"), fig, { legend: $("legend-spectrum"), height: 330 });
}

function render(body) {
  page = body;
  const result = body.result;
  $("summary").hidden = false;
  const rec = result.recommended;
  $("recommended").textContent = rec;
  $("fixed-pick").textContent = `${result.fixed_pick.name} at ${result.fixed_pick.frequency_hz.toFixed(1)} Hz`;
  $("warnings").replaceChildren(...result.warnings.map((w) => el("li", { text: `warning: ${w}` })));
  $("table").textContent = body.table;
  $("candidates").replaceChildren(header(), ...body.candidates.map((c, i) => row(c, () => choose("candidates", i), `show ${c.name}`)));
  $("pareto").replaceChildren(header(), ...body.pareto.map((c, i) => row(c, () => choose("pareto", i), `show Pareto point ${i + 1}`)));
  drawFigure($("chart-pareto"), body.figures[1], {
    legend: $("legend-pareto"), height: 330,
    // The front's own markers are the unlabelled circles, one per point in order.
    clickable: (m) => m.label === "" && m.points.length === body.pareto.length,
    onClick: (p) => choose("pareto", p.index),
  });
  const k = body.candidates.findIndex((c) => c.name === rec);
  choose("candidates", Math.max(0, k));
  document.body.dataset.state = "tuned";
}

async function run() {
  if (!files.length) { status("choose a file first"); return; }
  const form = new FormData();
  for (const f of files) form.append("file", f, f.name);
  form.append("firmware", $("firmware").value);
  if ($("psd").value) form.append("psd", $("psd").value);
  if ($("axis").value) form.append("axis", $("axis").value);
  form.append("drift", $("drift").value);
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
  try {
    const response = await fetch("/api/tuner", { method: "POST", body: form, headers: { Accept: "text/event-stream" }, signal: controller.signal });
    if (!response.ok) {
      const text = await response.text();
      let e; try { e = JSON.parse(text); } catch { e = { code: `HTTP ${response.status}`, message: text }; }
      throw e;
    }
    await readEvents(response, (name, data) => {
      if (name === "progress") {
        const p = JSON.parse(data);
        $("progress").dataset.events = String(Number($("progress").dataset.events || 0) + 1);
        const done = p.stage === "fixed" ? 0.1 * p.fraction : 0.1 + 0.9 * p.fraction;
        $("progress").value = done;
        status(`${p.stage === "fixed" ? "fixed families" : "custom design"} ${(100 * done).toFixed(0)} %`);
      } else if (name === "result") {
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
$("copy").addEventListener("click", async () => { $("copied").textContent = (await copy($("config").textContent)) ? "copied" : "could not copy"; });
$("download").addEventListener("click", () => download(page && page.firmware === "rrf" ? "shaper.g" : "printer.cfg", $("config").textContent));

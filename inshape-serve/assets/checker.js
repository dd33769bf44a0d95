// The checker: firmware lines (or any shaper `check --shaper` reads) held
// to a spec; the certificate exactly as `inshape check --format table` prints it.

import { api, $, el, status, describe } from "./common.js";

const FORMATS = ["auto", "json", "csv", "klipper", "klipper-fork", "rrf", "rrf35"];

async function run() {
  const form = new FormData();
  form.append("spec", $("spec").value);
  if ($("shaper").value.trim()) form.append("shaper", new Blob([$("shaper").value]), "shaper.txt");
  form.append("shaper_format", $("shaper-format").value);
  form.append("format", "table");
  status("checking…");
  const r = await api("/api/check", { body: form });
  const verdict = $("verdict");
  $("error").hidden = true;
  if (r.status === 200) {
    $("certificate").textContent = r.body;
    verdict.textContent = "PASSED";
    verdict.className = "badge passed";
    document.body.dataset.state = "passed";
  } else if (r.status === 422 && r.body.certificate) {
    $("certificate").textContent = r.body.certificate;
    verdict.textContent = "FAILED";
    verdict.className = "badge failed";
    $("error").hidden = false;
    $("error").textContent = describe(r.body);
    document.body.dataset.state = "failed";
  } else {
    $("certificate").textContent = "";
    verdict.textContent = "";
    verdict.className = "badge";
    $("error").hidden = false;
    const where = r.body && r.body.line ? `${r.body.file}:${r.body.line}:${r.body.column}: ` : "";
    $("error").textContent = where + describe(r.body);
    document.body.dataset.state = "error";
  }
  status(`HTTP ${r.status}`);
}

async function start() {
  $("shaper-format").replaceChildren(...FORMATS.map((f) => el("option", { value: f, text: f })));
  const specs = await (await fetch("/assets/specs.json")).json();
  $("spec").value = specs["two-hump-ei"];
  $("run").addEventListener("click", run);
}

start();

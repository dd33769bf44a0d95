// Shared helpers of the three pages: the API, small DOM helpers, copy and download.

/** Calls the API; resolves to {status, ok, type, body (JSON or text)}. */
export async function api(path, { method = "POST", body, type, signal, accept } = {}) {
  const headers = {};
  if (type) headers["Content-Type"] = type;
  if (accept) headers["Accept"] = accept;
  const response = await fetch(path, { method, body, headers, signal });
  const contentType = response.headers.get("content-type") || "";
  const text = await response.text();
  let parsed = text;
  if (contentType.startsWith("application/json")) {
    try { parsed = JSON.parse(text); } catch { parsed = text; }
  }
  return { status: response.status, ok: response.ok, type: contentType, body: parsed };
}

/** Reads a server-sent event stream from a fetch response, calling onEvent(name, data). */
export async function readEvents(response, onEvent) {
  const reader = response.body.getReader();
  const decoder = new TextDecoder();
  let buffer = "";
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    buffer += decoder.decode(value, { stream: true });
    let cut;
    while ((cut = buffer.indexOf("\n\n")) >= 0) {
      const block = buffer.slice(0, cut);
      buffer = buffer.slice(cut + 2);
      let name = "message";
      const data = [];
      for (const line of block.split("\n")) {
        if (line.startsWith("event:")) name = line.slice(6).trim();
        else if (line.startsWith("data:")) data.push(line.slice(5).replace(/^ /, ""));
      }
      if (data.length) onEvent(name, data.join("\n"));
    }
  }
}

/**
 * Calls the API asking for server-sent events: onProgress(data) for each
 * progress event; resolves as api() does, to the result's {status: 200, body}
 * or the error event's {status, body}. An answer refused before the stream
 * (a bad request) comes as it is.
 */
export async function apiEvents(path, { body, type, signal, onProgress }) {
  const headers = { Accept: "text/event-stream" };
  if (type) headers["Content-Type"] = type;
  const response = await fetch(path, { method: "POST", body, headers, signal });
  if (!(response.headers.get("content-type") || "").startsWith("text/event-stream")) {
    const text = await response.text();
    let parsed = text;
    try { parsed = JSON.parse(text); } catch { parsed = text; }
    return { status: response.status, ok: response.ok, body: parsed };
  }
  let answer = { status: 0, ok: false, body: { code: "network", message: "the event stream ended without an answer" } };
  const parse = (data) => { try { return JSON.parse(data); } catch { return data; } };
  await readEvents(response, (name, data) => {
    if (name === "progress" && onProgress) onProgress(JSON.parse(data));
    else if (name === "result") answer = { status: 200, ok: true, body: parse(data) };
    else if (name === "error") {
      const e = parse(data);
      answer = { status: e.status || 500, ok: false, body: e };
    }
  });
  return answer;
}

/** document.getElementById. */
export const $ = (id) => document.getElementById(id);

/** A new element with attributes and children. */
export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) e.append(c);
  return e;
}

/** The status line. */
export function status(text) {
  const s = $("status");
  if (s) s.textContent = text;
}

/** An API error object as one line: `code: message` and the hint. */
export function describe(error) {
  if (!error || typeof error !== "object") return String(error);
  const hint = error.hint ? `\nhelp: ${error.hint}` : "";
  return `${error.code}: ${error.message}${hint}`;
}

/** Copies text to the clipboard (falls back to a selected textarea). */
export async function copy(text) {
  try {
    await navigator.clipboard.writeText(text);
    return true;
  } catch {
    const t = el("textarea", {}, text);
    document.body.append(t);
    t.select();
    const done = document.execCommand("copy");
    t.remove();
    return done;
  }
}

/** Offers text as a file download. */
export function download(name, text, type = "text/plain") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = el("a", { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/** Tabs with arrow-key navigation (WAI-ARIA tabs): calls onSelect(key). */
export function tabs(list, keys, labels, onSelect) {
  list.replaceChildren();
  const buttons = keys.map((key, i) =>
    el("button", {
      role: "tab", id: `tab-${key}`, "data-key": key,
      "aria-selected": i === 0 ? "true" : "false", tabindex: i === 0 ? "0" : "-1",
      onclick: () => select(i, false),
    }, labels[i]));
  function select(i, focus) {
    buttons.forEach((b, k) => {
      b.setAttribute("aria-selected", k === i ? "true" : "false");
      b.tabIndex = k === i ? 0 : -1;
    });
    if (focus) buttons[i].focus();
    onSelect(keys[i]);
  }
  list.addEventListener("keydown", (e) => {
    const i = buttons.indexOf(document.activeElement);
    if (i < 0) return;
    if (e.key === "ArrowRight") { select((i + 1) % buttons.length, true); e.preventDefault(); }
    if (e.key === "ArrowLeft") { select((i - 1 + buttons.length) % buttons.length, true); e.preventDefault(); }
    if (e.key === "Home") { select(0, true); e.preventDefault(); }
    if (e.key === "End") { select(buttons.length - 1, true); e.preventDefault(); }
  });
  list.append(...buttons);
  return { select: (key) => select(Math.max(0, keys.indexOf(key)), false) };
}

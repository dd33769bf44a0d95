// A library figure (the JSON of /api/designer and /api/tuner: the same series,
// markers, shaded regions and notes `inshape plot` draws as SVG) on a uPlot chart.
// uPlot is loaded as a classic script before the page's modules.

const uPlot = window.uPlot;

/** Linear interpolation of sorted points [[x, y]] at x (null outside). */
export function valueAt(points, x) {
  if (!points.length || x < points[0][0] || x > points[points.length - 1][0]) return null;
  let lo = 0, hi = points.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (points[mid][0] <= x) lo = mid; else hi = mid;
  }
  const [x0, y0] = points[lo], [x1, y1] = points[hi];
  return x1 === x0 ? y0 : y0 + (y1 - y0) * (x - x0) / (x1 - x0);
}

function short(v) {
  const a = Math.abs(v);
  if (a === 0) return "0";
  if (a >= 1000 || a < 0.01) return v.toExponential(1);
  return Number(v.toPrecision(3)).toString();
}

/** The uPlot options and data of a figure. */
function build(fig, opts) {
  const lines = fig.series.filter((s) => s.points.length);
  const markers = fig.markers.filter((m) => m.points.length);
  const all = new Set();
  for (const s of lines) for (const p of s.points) all.add(p[0]);
  for (const m of markers) for (const p of m.points) all.add(p[0]);
  const x = Float64Array.from(all).sort();
  const index = new Map();
  x.forEach((v, i) => index.set(v, i));
  const data = [x];
  const series = [{ label: fig.x_label }];
  const column = (points) => {
    const y = new Array(x.length).fill(null);
    for (const [px, py] of points) y[index.get(px)] = py;
    return y;
  };
  for (const s of lines) {
    data.push(column(s.points));
    series.push({
      label: s.label || " ", stroke: s.color, width: s.style === "thin" ? 1 : 2,
      dash: s.style === "dashed" ? [6, 4] : undefined, spanGaps: true,
      points: { show: false }, scale: s.axis === "right" && fig.y2 && fig.y2.range ? "y2" : "y",
    });
  }
  for (const m of markers) {
    data.push(column(m.points));
    const filled = m.shape !== "circle" && m.shape !== "ring";
    series.push({
      label: m.label || " ", stroke: m.color, paths: () => null, scale: "y",
      points: { show: true, size: m.shape === "dot" ? 12 : m.shape === "ring" ? 18 : 8, width: 2, stroke: m.color, fill: filled ? m.color : "#fff" },
    });
  }
  const scales = { x: { time: false }, y: {} };
  if (fig.x_range) scales.x.range = fig.x_range;
  // Auto ranges with a margin, so that points on an edge stay clickable.
  const padded = (u, lo, hi) => {
    const span = hi - lo || Math.abs(hi) || 1;
    return [lo - 0.04 * span, hi + 0.06 * span];
  };
  if (!fig.x_range) scales.x.range = padded;
  scales.y.range = fig.y_range ? fig.y_range : padded;
  const axes = [
    { scale: "x", label: fig.x_label, labelSize: 20, size: 36 },
    { scale: "y", label: fig.y_label, labelSize: 20, size: 56 },
  ];
  if (fig.x2 && fig.x2.factor) {
    const f = fig.x2.factor;
    axes.push({ scale: "x", side: 0, label: fig.x2.label, labelSize: 20, size: 36, grid: { show: false },
      values: (u, vals) => vals.map((v) => short(v * f)) });
  }
  if (fig.y2 && fig.y2.range) {
    scales.y2 = { range: fig.y2.range };
    axes.push({ scale: "y2", side: 1, label: fig.y2.label, labelSize: 20, size: 50, grid: { show: false } });
  } else if (fig.y2 && fig.y2.factor) {
    const f = fig.y2.factor;
    axes.push({ scale: "y", side: 1, label: fig.y2.label, labelSize: 20, size: 50, grid: { show: false },
      values: (u, vals) => vals.map((v) => short(v * f)) });
  }
  return { data, series, scales, axes, lines, markers };
}

function legend(box, built) {
  box.replaceChildren();
  const items = [...built.lines.map((s) => [s.label, s.color, s.style === "dashed" ? "dashed" : ""]),
    ...built.markers.map((m) => [m.label, m.color, "marker"])];
  for (const [label, color, kind] of items) {
    if (!label) continue;
    const span = document.createElement("span");
    span.textContent = label;
    span.style.setProperty("--c", color);
    if (kind) span.className = kind;
    box.append(span);
  }
}

/**
 * Draws `fig` into `target` (reusing its chart when the series are the same),
 * with the legend into `opts.legend`. opts.onHover(x, values) gets the x under
 * the cursor and every line's interpolated value; opts.onClick(point) the
 * nearest marker point ({series, index, x, y}) of the markers labelled
 * opts.clickable; opts.onDraw() runs after each draw.
 */
export function drawFigure(target, fig, opts = {}) {
  const built = build(fig, opts);
  if (opts.legend) legend(opts.legend, built);
  const key = JSON.stringify([built.series.map((s) => [s.label, s.stroke, s.scale]), built.axes.map((a) => a.label), fig.x_range, fig.y_range]);
  const state = target._figure || {};
  state.fig = fig;
  state.built = built;
  state.opts = opts;
  target._figure = state;
  if (state.u && state.key === key) {
    state.u.setData(built.data, true);
    return state.u;
  }
  if (state.u) state.u.destroy();
  const regions = (u) => {
    const { ctx } = u;
    ctx.save();
    for (const r of state.fig.regions) {
      const x0 = u.valToPos(r.x[0], "x", true), x1 = u.valToPos(r.x[1], "x", true);
      const y0 = u.valToPos(r.y[0], "y", true), y1 = u.valToPos(r.y[1], "y", true);
      ctx.fillStyle = r.color + "40";
      ctx.fillRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0), Math.abs(y1 - y0));
    }
    ctx.restore();
  };
  const notes = (u) => {
    const { ctx } = u;
    ctx.save();
    ctx.font = `${12 * devicePixelRatio}px sans-serif`;
    ctx.textAlign = "center";
    for (const n of state.fig.notes) {
      ctx.fillStyle = n.color;
      ctx.fillText(n.text, u.valToPos(n.at[0], "x", true), u.valToPos(n.at[1], "y", true) - 8 * devicePixelRatio);
    }
    ctx.restore();
    if (state.opts.onDraw) state.opts.onDraw();
  };
  const hover = (u) => {
    if (!state.opts.onHover || u.cursor.left == null || u.cursor.left < 0) return;
    const xv = u.posToVal(u.cursor.left, "x");
    const values = state.built.lines.filter((s) => s.label).map((s) => ({ label: s.label, color: s.color, y: valueAt(s.points, xv) }));
    state.opts.onHover(xv, values);
  };
  const u = new uPlot({
    width: Math.max(320, target.clientWidth || 640),
    height: opts.height || 340,
    series: built.series, scales: built.scales, axes: built.axes,
    legend: { show: false },
    cursor: { drag: { x: false, y: false }, points: { show: false } },
    hooks: { drawClear: [regions], draw: [notes], setCursor: [hover] },
  }, built.data, target);
  // On the whole chart: a point on the plot's edge may sit under an axis.
  u.root.addEventListener("click", (e) => {
    if (!state.opts.onClick) return;
    const rect = u.over.getBoundingClientRect();
    const px = e.clientX - rect.left, py = e.clientY - rect.top;
    let best = null;
    state.built.markers.forEach((m, k) => {
      if (state.opts.clickable && !state.opts.clickable(m)) return;
      m.points.forEach(([x, y], i) => {
        const cx = u.valToPos(x, "x"), cy = u.valToPos(y, "y");
        // A point outside the plot (a zoomed range) is not there to click.
        if (cx < 0 || cy < 0 || cx > rect.width || cy > rect.height) return;
        const dx = cx - px, dy = cy - py;
        const d = dx * dx + dy * dy;
        if (!best || d < best.d) best = { d, series: k, index: i, x, y };
      });
    });
    if (best && best.d < 40 * 40) state.opts.onClick(best);
  });
  state.u = u;
  state.key = key;
  if (!target._resize) {
    target._resize = new ResizeObserver(() => {
      const s = target._figure;
      if (s && s.u && target.clientWidth) s.u.setSize({ width: target.clientWidth, height: s.opts.height || 340 });
    });
    target._resize.observe(target);
  }
  return u;
}

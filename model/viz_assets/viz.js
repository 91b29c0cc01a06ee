// The /viz page: send a v1 request to /predict and draw what the model saw and said, in SVG
// (hand-written, no library, no request outside this server). window.__viz exposes what was
// drawn, for the browser test.
"use strict";

const SVG_NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
const state = { view: null, card: null };
window.__viz = { ready: false, modePaths: 0, tailIndex: [] };

function headers(extra) {
  const h = Object.assign({}, extra || {});
  const token = $("token").value || sessionStorage.getItem("saml-token") || "";
  if (token) { h["Authorization"] = "Bearer " + token; sessionStorage.setItem("saml-token", token); }
  return h;
}

async function getJSON(url) {
  const r = await fetch(url, { headers: headers() });
  if (!r.ok) throw new Error(url + ": HTTP " + r.status);
  return r.json();
}

function el(name, attrs, parent) {
  const e = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function title(node, text) { el("title", {}, node).textContent = text; }

// world (x, y) -> SVG (x, -y): north up
const pts = (xs, ys) => xs.map((x, i) => `${x.toFixed(3)},${(-ys[i]).toFixed(3)}`).join(" ");

function band(xs, ys, across) {
  // a polygon |across| metres either side of the path (the Laplace scale across the heading)
  const left = [], right = [];
  for (let i = 0; i < xs.length; i++) {
    const j0 = Math.max(0, i - 1), j1 = Math.min(xs.length - 1, i + 1);
    let dx = xs[j1] - xs[j0], dy = ys[j1] - ys[j0];
    const n = Math.hypot(dx, dy) || 1; dx /= n; dy /= n;
    const s = across[i];
    left.push(`${(xs[i] - dy * s).toFixed(3)},${(-(ys[i] + dx * s)).toFixed(3)}`);
    right.push(`${(xs[i] + dy * s).toFixed(3)},${(-(ys[i] - dx * s)).toFixed(3)}`);
  }
  return left.concat(right.reverse()).join(" ");
}

function bounds(request, response) {
  const xs = [], ys = [];
  for (const a of request.agents) { xs.push(...a.x); ys.push(...a.y); }
  for (const p of response.predictions) for (const m of p.modes) { xs.push(...m.x); ys.push(...m.y); }
  const pad = 10;
  const x0 = Math.min(...xs) - pad, x1 = Math.max(...xs) + pad;
  const y0 = Math.min(...ys) - pad, y1 = Math.max(...ys) + pad;
  return { x: x0, y: -y1, w: x1 - x0, h: y1 - y0 };
}

function draw(request, futures, response) {
  const svg = $("scene");
  svg.innerHTML = "";
  const v = bounds(request, response);
  state.view = v;
  svg.setAttribute("viewBox", `${v.x} ${v.y} ${v.w} ${v.h}`);
  const g = el("g", {}, svg);
  const lanes = el("g", { id: "lanes" }, g);
  for (const lane of request.lanes || []) {
    const line = el("polyline", { class: "lane", points: pts(lane.points.map((p) => p[0]), lane.points.map((p) => p[1])) }, lanes);
    title(line, "lane " + lane.id);
  }
  const hist = el("g", { id: "histories" }, g);
  for (const a of request.agents) {
    const line = el("polyline", { class: "history", points: pts(a.x, a.y) }, hist);
    title(line, `${a.id} (${a.type}), t ${a.t[0]} … ${a.t[a.t.length - 1]} s`);
    el("circle", { class: "target-dot", cx: a.x[a.x.length - 1], cy: -a.y[a.y.length - 1], r: 0.8 }, hist);
    const f = futures[a.id];
    if (f) title(el("polyline", { class: "truth", points: pts(f.x, f.y) }, hist), a.id + " ground truth");
  }
  const modes = el("g", { id: "modes" }, g);
  let paths = 0;
  for (const p of response.predictions) {
    const best = p.modes[0].probability || 1;
    // least likely first, so the most likely (red) is drawn on top
    p.modes.slice().reverse().forEach((m, r) => {
      const k = p.modes.length - 1 - r;
      const colour = k === 0 ? "#d00000" : "#ff7a9a";
      const opacity = k === 0 ? 1 : Math.max(0.15, m.probability / best);
      el("polygon", { class: "band", points: band(m.x, m.y, m.scale_across), fill: colour,
                      "fill-opacity": (0.12 * opacity).toFixed(3) }, modes);
      const path = el("path", { class: "mode", d: "M" + pts(m.x, m.y).replace(/ /g, " L"), stroke: colour,
                                "stroke-opacity": opacity.toFixed(3), "data-agent": p.agent_id,
                                "data-mode": k, "data-probability": m.probability }, modes);
      title(path, `${p.agent_id} mode ${k}: p = ${m.probability.toFixed(3)}`);
      paths++;
      m.x.forEach((x, i) => {
        const dot = el("circle", { class: "step", cx: x, cy: -m.y[i], r: 0.35, fill: colour,
                                   "fill-opacity": opacity.toFixed(3) }, modes);
        title(dot, `${p.agent_id} mode ${k}: t = ${p.t[i].toFixed(2)} s, p = ${m.probability.toFixed(3)}, ` +
                   `(${x.toFixed(1)}, ${m.y[i].toFixed(1)}) m`);
      });
    });
  }
  window.__viz = { ready: true, modePaths: paths, tailIndex: response.predictions.map((p) => p.tail_index) };
}

function percentile(z) {  // the normal CDF (Abramowitz-Stegun 7.1.26), as a percentage
  const t = 1 / (1 + 0.3275911 * Math.abs(z) / Math.SQRT2);
  const erf = 1 - t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))) *
    Math.exp(-z * z / 2);
  return 50 * (1 + Math.sign(z) * erf);
}

function panel(response) {
  const out = $("panel");
  out.innerHTML = "";
  const norm = state.card && state.card.metric_normalization;
  for (const p of response.predictions) {
    const h = document.createElement("h2");
    h.textContent = `target ${p.agent_id}`;
    out.appendChild(h);
    const ti = document.createElement("div");
    ti.className = "ti";
    ti.dataset.agent = p.agent_id;
    const std = p.tail_index_std == null ? "" : ` ± ${p.tail_index_std.toFixed(3)}`;
    ti.textContent = `TI ${p.tail_index.toFixed(3)}${std} · category ${p.tail_category}`;
    out.appendChild(ti);
    const names = Object.keys(p.metrics);
    names.forEach((name, i) => {
      const value = p.metrics[name];
      const row = document.createElement("div");
      row.className = "bar";
      let z = null;
      if (norm) z = (Math.log1p(Math.max(value, 0)) - norm.mean[i]) / Math.max(norm.std[i], 1e-9);
      const fill = z == null ? 0 : Math.min(100, Math.max(0, percentile(z)));
      row.innerHTML = `<span>${name}</span><span class="track"><span class="fill" style="width:${fill}%"></span>` +
        `<span class="mean" style="left:50%"></span></span><span>${value.toPrecision(3)}</span>`;
      row.title = z == null ? `${name} = ${value}` :
        `${name} = ${value}: ${fill.toFixed(0)}th percentile of training (z = ${z.toFixed(2)})`;
      out.appendChild(row);
    });
  }
}

function splitFutures(request) {
  const futures = {};
  const sent = JSON.parse(JSON.stringify(request));
  for (const a of sent.agents || []) {
    if (a.future) { futures[a.id] = a.future; delete a.future; }
  }
  return { sent, futures };
}

async function forecast() {
  const status = $("status");
  status.className = "";
  let request;
  try { request = JSON.parse($("request").value); } catch (e) {
    status.className = "error"; status.textContent = "not JSON: " + e.message; return;
  }
  const { sent, futures } = splitFutures(request);
  status.textContent = "forecasting …";
  const r = await fetch("/predict", { method: "POST", headers: headers({ "Content-Type": "application/json" }),
                                      body: JSON.stringify(sent) });
  const body = await r.json();
  if (!r.ok) {
    status.className = "error";
    status.textContent = `${r.status} ${body.error}: ` + (body.detail || []).map((d) => `${d.field}: ${d.message}`).join("; ");
    return;
  }
  status.textContent = `${body.predictions.length} target(s), model ${body.model.name} ${body.model.version} (${body.model.backend})`;
  draw(sent, futures, body);
  panel(body);
}

function enablePanZoom(svg) {
  let drag = null;
  const apply = () => { const v = state.view; svg.setAttribute("viewBox", `${v.x} ${v.y} ${v.w} ${v.h}`); };
  svg.addEventListener("wheel", (e) => {
    if (!state.view) return;
    e.preventDefault();
    const v = state.view, r = svg.getBoundingClientRect();
    const fx = (e.clientX - r.left) / r.width, fy = (e.clientY - r.top) / r.height;
    const s = e.deltaY > 0 ? 1.2 : 1 / 1.2;
    const w = v.w * s, h = v.h * s;
    state.view = { x: v.x + (v.w - w) * fx, y: v.y + (v.h - h) * fy, w, h };
    apply();
  }, { passive: false });
  svg.addEventListener("mousedown", (e) => { if (state.view) drag = { x: e.clientX, y: e.clientY, v: state.view }; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const r = svg.getBoundingClientRect();
    const k = Math.max(drag.v.w / r.width, drag.v.h / r.height);
    state.view = Object.assign({}, drag.v, { x: drag.v.x - (e.clientX - drag.x) * k, y: drag.v.y - (e.clientY - drag.y) * k });
    apply();
  });
}

function initEmbedded(embedded) {
  // saml plot --html: the windows and their forecasts are in the file; nothing is fetched
  state.card = embedded.card;
  for (const id of ["file", "request", "token", "forecast"]) {
    const node = $(id); (node.closest("label") || node).style.display = "none";
  }
  document.querySelector("label[for=request]").style.display = "none";
  embedded.windows.forEach((w, i) => {
    const o = document.createElement("option"); o.value = i; o.textContent = w.name; $("example").appendChild(o);
  });
  const show = (i) => {
    const w = embedded.windows[i];
    $("status").textContent = w.name;
    draw(w.request, w.futures, w.response);
    panel(w.response);
  };
  $("example").addEventListener("change", (e) => { if (e.target.value !== "") show(Number(e.target.value)); });
  $("example").value = "0";
  show(0);
}

async function init() {
  enablePanZoom($("scene"));
  if (window.__SAML_EMBEDDED) { initEmbedded(window.__SAML_EMBEDDED); return; }
  $("forecast").addEventListener("click", forecast);
  $("file").addEventListener("change", async (e) => { $("request").value = await e.target.files[0].text(); });
  try { state.card = await getJSON("/v1/model"); } catch (e) { /* a token may be needed first */ }
  try {
    for (const name of (await getJSON("/viz/examples")).examples) {
      const o = document.createElement("option"); o.value = o.textContent = name; $("example").appendChild(o);
    }
  } catch (e) { /* no examples in an installed package */ }
  $("example").addEventListener("change", async (e) => {
    if (e.target.value) $("request").value = JSON.stringify(await getJSON("/viz/examples/" + e.target.value), null, 1);
  });
  const event = new URLSearchParams(location.search).get("event");
  if (event) {
    const ev = await getJSON("/v1/tail-events/" + encodeURIComponent(event));
    if (ev.request) { $("request").value = JSON.stringify(ev.request, null, 1); await forecast(); }
  }
}

init();

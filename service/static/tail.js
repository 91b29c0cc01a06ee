// The /viz/tail page: the tail-event explorer's table (GET /v1/tail-events), sortable, each row
// opening its scene in /viz.
"use strict";

const $ = (id) => document.getElementById(id);
let events = [], sortKey = "time", ascending = false;

function headers() {
  const token = $("token").value || sessionStorage.getItem("saml-token") || "";
  if (token) sessionStorage.setItem("saml-token", token);
  return token ? { Authorization: "Bearer " + token } : {};
}

function value(e, key) { return key === "top" ? e.top_metrics.map((m) => m.name).join(" ") : e[key]; }

function render() {
  const rows = events.slice().sort((a, b) => {
    const x = value(a, sortKey), y = value(b, sortKey);
    return (x < y ? -1 : x > y ? 1 : 0) * (ascending ? 1 : -1);
  });
  const body = document.querySelector("#events tbody");
  body.innerHTML = "";
  for (const e of rows) {
    const tr = document.createElement("tr");
    tr.dataset.id = e.id;
    const cells = [new Date(e.time * 1000).toISOString().replace("T", " ").slice(0, 23), e.scene_id ?? "", e.agent_id,
      e.tail_index.toFixed(3), e.tail_category,
      e.top_metrics.map((m) => `${m.name} (z ${m.z.toFixed(1)})`).join(", "), e.latency_ms.toFixed(1)];
    for (const c of cells) { const td = document.createElement("td"); td.textContent = c; tr.appendChild(td); }
    if (e.has_request) tr.addEventListener("click", () => { location.href = "/viz?event=" + e.id; });
    body.appendChild(tr);
  }
}

async function load() {
  const r = await fetch("/v1/tail-events", { headers: headers() });
  if (!r.ok) { $("status").className = "error"; $("status").textContent = "HTTP " + r.status; return; }
  const body = await r.json();
  events = body.events;
  $("status").textContent = `${events.length} of the last ${body.capacity} tail events (category ≥ ${body.min_category})`;
  render();
}

document.querySelectorAll("#events th").forEach((th) => th.addEventListener("click", () => {
  ascending = sortKey === th.dataset.key ? !ascending : false;
  sortKey = th.dataset.key;
  render();
}));
$("token").addEventListener("change", load);
fetch("/viz/config").then((r) => r.json()).then((c) => {
  if (c.grafana_url) $("grafana").innerHTML = ` · <a href="${encodeURI(c.grafana_url)}">Grafana: tail-event rate by category</a>`;
}).catch(() => {});
load();

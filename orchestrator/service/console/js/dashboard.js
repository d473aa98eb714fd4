// A small dashboard of the fleet's counters (/metrics) and the recovery strategies' success rate
// (a SPARQL query over the history), drawn as plain SVG bar charts.
import { api, authHeaders } from "./api.js";
import { h, svg } from "./dom.js";

const SUCCESS = `SELECT ?strategy (COUNT(?decision) AS ?decisions) (SUM(?ok) AS ?succeeded)
WHERE { ?decision a amr:RecoveryDecision ; amr:strategy ?strategy ; amr:ofMission ?mission .
  BIND(IF(EXISTS { ?mission amr:outcome amr:MissionCompleted }, 1, 0) AS ?ok) }
GROUP BY ?strategy ORDER BY ?strategy`;

// {metric: {label value: number}} from the Prometheus text exposition.
export function parseMetrics(text) {
  const out = {};
  for (const line of text.split("\n")) {
    const m = line.match(/^(amrorch_[a-z_]+)\{[a-z_]+="([^"]*)"\} ([0-9.e+-]+)$/);
    if (m) (out[m[1]] ||= {})[m[2]] = Number(m[3]);
  }
  return out;
}

function bars(name, title, data, unit = "") {
  const entries = Object.entries(data).sort((a, b) => b[1] - a[1] || a[0].localeCompare(b[0]));
  const max = Math.max(1, ...entries.map(([, v]) => v));
  const row = 22, labelW = 150, barW = 160;
  const width = labelW + barW + 60, height = Math.max(1, entries.length) * row + 4;
  const chart = svg("svg", { class: "bars", width, height, viewBox: `0 0 ${width} ${height}`, role: "img", "aria-label": title },
    entries.map(([k, v], i) => svg("g", { transform: `translate(0,${i * row + 2})`, "data-bar": k, "data-value": String(v) },
      svg("text", { x: labelW - 6, y: 14, "text-anchor": "end" }, k),
      svg("rect", { x: labelW, y: 3, width: Math.max(1, (v / max) * barW), height: row - 8 }),
      svg("text", { x: labelW + (v / max) * barW + 6, y: 14 }, `${+v.toFixed(1)}${unit}`))));
  return h("figure", { class: "chart", dataset: { chart: name } }, h("figcaption", {}, title), entries.length ? chart : h("p", { class: "muted" }, "Nothing yet."));
}

export async function dashboard() {
  const metrics = parseMetrics(await (await api("/metrics", { raw: true })).text());
  const rates = {};
  try {
    const r = await fetch("/sparql", { method: "POST", headers: authHeaders({ "Content-Type": "application/sparql-query", Accept: "application/sparql-results+json" }), body: SUCCESS });
    if (r.ok) {
      for (const b of (await r.json()).results.bindings) {
        rates[b.strategy.value.replace(/^.*[#/]/, "")] = (100 * Number(b.succeeded.value)) / Number(b.decisions.value);
      }
    }
  } catch { /* no SPARQL endpoint: the counters still show */ }
  return h("div", { class: "dashboard" },
    bars("missions", "Missions by state", metrics.amrorch_missions || {}),
    bars("failures", "Failures by kind", metrics.amrorch_failures_total || {}),
    bars("recoveries", "Recovery strategies chosen", metrics.amrorch_recovery_decisions_total || {}),
    bars("success", "Recovery strategies: missions completed after them", rates, " %"));
}

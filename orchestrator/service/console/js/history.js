// History: SPARQL over the whole log (the /sparql endpoint), the examples of docs/queries one click
// away, the answer as a table, and CSV or JSON downloads of the same query.
import { api, authHeaders } from "./api.js";
import { h, table } from "./dom.js";
import { dashboard } from "./dashboard.js";

async function run(query, accept) {
  const r = await fetch("/sparql", { method: "POST", headers: authHeaders({ "Content-Type": "application/sparql-query", Accept: accept }), body: query });
  if (r.status === 401) throw Object.assign(new Error("sign in needed"), { status: 401 });
  if (!r.ok) throw new Error(`${r.status}: ${(await r.text()).slice(0, 500)}`);
  return r;
}

export async function historyPage(main) {
  const examples = await api("/sparql/examples");
  const box = h("textarea", { id: "sparql", rows: "12", spellcheck: "false", "aria-label": "SPARQL query" }, examples[0]?.query || "SELECT * WHERE { ?s ?p ?o } LIMIT 10");
  const out = h("div", { id: "sparql-result" });
  const error = h("p", { class: "error", role: "alert" });
  const go = async () => {
    error.textContent = "";
    out.replaceChildren(h("p", { class: "muted" }, "Running…"));
    try {
      const data = await (await run(box.value, "application/sparql-results+json")).json();
      if (data.boolean !== undefined) return out.replaceChildren(h("p", {}, `Answer: ${data.boolean}`));
      const vars = data.head.vars;
      out.replaceChildren(h("p", { class: "muted" }, `${data.results.bindings.length} rows`),
        table(vars.map((v) => ({ label: v, cell: (b) => b[v]?.value.replace(/^.*[#/]/, "") ?? "" })), data.results.bindings));
    } catch (err) { out.replaceChildren(); error.textContent = err.message; }
  };
  const download = async (accept, ext) => {
    try {
      const blob = await (await run(box.value, accept)).blob();
      const a = h("a", { href: URL.createObjectURL(blob), download: `amrorch-query.${ext}` });
      document.body.append(a);
      a.click();
      a.remove();
    } catch (err) { error.textContent = err.message; }
  };
  const board = h("section", { class: "panel" }, h("h2", {}, "Dashboard"), await dashboard());
  main.append(h("h1", {}, "History"), board, h("h2", {}, "Query the history (SPARQL)"),
    h("p", { class: "examples" }, "Examples: ", examples.map((e) => h("button", { class: "chip", title: e.title, onclick: () => { box.value = e.query; go(); } }, e.name))),
    box,
    h("p", {}, h("button", { class: "primary", onclick: go }, "Run query"), " ",
      h("button", { onclick: () => download("text/csv", "csv") }, "Download CSV"), " ",
      h("button", { onclick: () => download("application/sparql-results+json", "json") }, "Download JSON")),
    error, out);
  return {};
}

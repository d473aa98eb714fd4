// One mission: goal and orders, the plan, the behavior tree, failures with their diagnosis and
// recovery (rule, candidates, the chosen one), help requests and the timeline; live.
import { api } from "./api.js";
import { bus, debounce } from "./live.js";
import { fmt, h, table } from "./dom.js";
import { missionControls } from "./controls.js";
import { drawTree } from "./tree.js";

function section(title, ...content) {
  return h("section", { class: "panel" }, h("h2", {}, title), ...content);
}

function failures(events) {
  const byId = new Map();
  for (const e of events) {
    const p = e.payload;
    if (!p.failure_id) continue;
    const f = byId.get(p.failure_id) || { id: p.failure_id };
    if (e.event_type === "FailureDetected") f.detected = p;
    if (e.event_type === "FailureDiagnosed") f.diagnosed = p;
    if (e.event_type === "RecoveryDecided") f.decided = p;
    byId.set(p.failure_id, f);
  }
  return [...byId.values()].filter((f) => f.detected);
}

function failureView(f) {
  const d = f.diagnosed, r = f.decided;
  const eq = r?.details?.equivalent;
  const chosen = r?.details?.chosen ?? eq?.chosen;
  return h("article", { class: "failure", dataset: { failure: f.id } },
    h("h3", {}, `${f.id}: ${f.detected.failure_kind || "unclassified"}`),
    h("p", {}, f.detected.symptom, h("span", { class: "muted" }, ` (task ${(f.detected.task || []).join(" ")}, from ${f.detected.source})`)),
    d ? h("p", {}, h("strong", {}, "Diagnosis: "), `${d.failure_class} (${(d.taxonomy || []).join(" ⊂ ")}); narrative ${d.narrative}; context ${d.priority} / ${d.time_constraint} / ${d.resources}`) : null,
    r ? h("p", {}, h("strong", {}, "Recovery: "), `${r.strategy} by rule `, h("code", { class: "rule" }, r.rule), r.details?.reason ? ` — ${r.details.reason}` : "") : null,
    eq?.candidates ? table([
      { label: "Candidate", cell: (c) => c.location === chosen ? h("strong", {}, `${c.location} ✓ chosen`) : c.location },
      { label: "Distance (m)", cell: (c) => fmt(c.distance, 2) },
      { label: "Available", key: "available" },
      { label: "Minimum", key: "minimum" },
      { label: "Spare", key: "spare" },
      { label: "Excluded", cell: (c) => c.excluded || "" },
    ], eq.candidates) : null,
    chosen && !eq ? h("p", {}, `Chosen: ${chosen}`) : null);
}

export async function missionPage(main, id) {
  const title = h("h1", {}, `Mission ${id}`);
  const parts = { head: h("div"), controls: h("div"), orders: h("div"), plan: h("div"), tree: h("div", { class: "scroll tree" }), failures: h("div"), help: h("div"), timeline: h("div") };
  main.append(title, parts.head, section("Commands", parts.controls),
    h("div", { class: "grid2" }, section("Goal and orders", parts.orders), section("Plan", parts.plan)),
    section("Behavior tree", h("p", { class: "legend" }, ["SUCCESS", "RUNNING", "FAILURE", "IDLE"].map((s) => h("span", { class: `chip s-${s.toLowerCase()}` }, s))), parts.tree),
    section("Failures and recovery", parts.failures), section("Help requests", parts.help), section("Timeline", parts.timeline));

  const catalog = await api("/world/catalog");
  const load = async () => {
    const [view, events, timeline] = await Promise.all([
      api(`/missions/${encodeURIComponent(id)}`), api(`/missions/${encodeURIComponent(id)}/events`), api(`/missions/${encodeURIComponent(id)}/timeline`),
    ]);
    const ended = ["completed", "aborted", "cancelled"].includes(view.state);
    // The commands are redrawn when the mission ends or their choices change, not on every event (a form being filled stays).
    const key = `${view.state === "halted" ? "running" : ended ? view.state : "open"}|${view.orders.map((o) => `${o.order_id}:${o.priority}`).join(",")}|${view.delivered.join(",")}`;
    if (parts.controls.dataset.key !== key) {
      parts.controls.dataset.key = key;
      parts.controls.replaceChildren(missionControls(view, catalog, load));
    }
    parts.head.replaceChildren(h("p", {}, h("span", { class: `state ${view.state}`, id: "mission-state-badge" }, view.state), ` robot ${view.robot} · ${view.events} events · ${fmt(view.sim_duration)} sim s`, view.reason ? h("span", { class: "error" }, ` · ${view.reason}`) : ""));
    parts.orders.replaceChildren(table([
      { label: "Order", key: "order_id" }, { label: "Component", cell: (o) => o.component || "any" }, { label: "Type", key: "component_type" },
      { label: "Qty", key: "quantity" }, { label: "To", key: "destination" }, { label: "Priority", key: "priority" },
      { label: "Delivered", cell: (o) => (view.delivered.includes(o.order_id) ? "✓" : "") },
    ], view.orders));
    const plans = events.filter((e) => e.event_type === "PlanProduced");
    const plan = plans.at(-1)?.payload;
    const started = events.filter((e) => e.event_type === "ActionStarted").map((e) => e.payload.action_id);
    const finished = new Set(events.filter((e) => e.event_type === "ActionFinished").map((e) => e.payload.action_id));
    const running = events.filter((e) => e.event_type === "ActionStarted" && !finished.has(e.payload.action_id)).at(-1)?.payload;
    parts.plan.replaceChildren(plan ? h("div", {},
      h("p", { class: "muted" }, `${plan.plan_id} by ${plan.planner}, cost ${plan.cost} (${plans.length} plan${plans.length > 1 ? "s" : ""})`),
      h("ol", { class: "plan" }, plan.actions.map((a) => h("li", { class: running && running.action === a[0] && running.args.join(" ") === a.slice(1).join(" ") ? "now" : "" }, a.join(" "))))) : h("p", { class: "muted" }, "No plan yet."));
    void started;
    parts.tree.replaceChildren(drawTree(events) || h("p", { class: "muted" }, "Not ticked yet."));
    const fs = failures(events);
    parts.failures.replaceChildren(...(fs.length ? fs.map(failureView) : [h("p", { class: "muted" }, "No failures.")]));
    parts.help.replaceChildren(view.help_requests.length ? table([
      { label: "Request", key: "request_id" }, { label: "Reason", key: "reason" },
      { label: "State", cell: (r) => (r.answered ? "answered" : h("a", { href: "#/inbox" }, "pending — answer in the inbox")) },
    ], view.help_requests) : h("p", { class: "muted" }, "None."));
    parts.timeline.replaceChildren(table([
      { label: "Sim t (s)", cell: (e) => fmt(e.sim_time) }, { label: "Event", key: "kind" }, { label: "What happened", key: "text" },
    ], timeline.entries), h("p", { class: "muted" }, `${timeline.ticks} behavior-tree ticks`));
  };
  await load();
  const soon = debounce(load, 300);
  const onLog = (e) => { const r = e.detail; if (r.stream_id === `mission-${id}` || r.metadata?.correlation_id === id) soon(); };
  bus.addEventListener("log", onLog);
  bus.addEventListener("reconnected", soon);
  return { stop: () => { bus.removeEventListener("log", onLog); bus.removeEventListener("reconnected", soon); } };
}

// Missions: a list filterable by state, refreshed as missions start and end.
import { api } from "./api.js";
import { bus, debounce } from "./live.js";
import { fmt, h, table } from "./dom.js";

const STATES = ["", "accepted", "running", "halted", "completed", "aborted"];
const WATCH = new Set(["GoalAccepted", "MissionCompleted", "MissionAborted", "FailureDetected", "HelpRequested", "PlanProduced"]);

export async function missionsPage(main, initial = "") {
  const state = h("select", { id: "mission-state", "aria-label": "state" }, STATES.map((s) => h("option", { value: s, selected: s === initial }, s || "any state")));
  const body = h("div");
  const load = async () => {
    const q = state.value ? `?state=${state.value}` : "";
    const rows = (await api(`/missions${q}`)).reverse();
    body.replaceChildren(rows.length ? table([
      { label: "Mission", cell: (m) => h("a", { href: `#/mission/${encodeURIComponent(m.mission_id)}` }, m.mission_id) },
      { label: "Robot", key: "robot" },
      { label: "State", cell: (m) => h("span", { class: `state ${m.state}` }, m.state) },
      { label: "Orders", cell: (m) => m.orders.map((o) => `${o.component || o.component_type}→${o.destination}`).join(", ") },
      { label: "Failures", cell: (m) => m.failures.length },
      { label: "Help", cell: (m) => m.help_requests.filter((r) => !r.answered).length || "" },
      { label: "Sim s", cell: (m) => fmt(m.sim_duration) },
    ], rows) : h("p", { class: "muted" }, "No missions in this state."));
  };
  state.addEventListener("change", () => { history.replaceState(null, "", `#/missions/${state.value}`); load(); });
  main.append(h("h1", {}, "Missions"), h("p", {}, h("label", {}, "State ", state), " ", h("a", { href: "#/goal" }, "New goal…")), body);
  await load();
  const soon = debounce(load, 400);
  const onLog = (e) => { if (WATCH.has(e.detail.event_type)) soon(); };
  bus.addEventListener("log", onLog);
  return { stop: () => bus.removeEventListener("log", onLog) };
}

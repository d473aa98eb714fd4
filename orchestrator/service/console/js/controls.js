// Commands an operator gives from the console: a running mission's cancel, new order and priority
// (POST /missions/{id}/cancel, POST /missions/{id}/orders, PATCH /missions/{id}), and a robot's
// service state (POST /robots/{id}/service). The server's refusals (409, 422) are shown where asked.
import { api } from "./api.js";
import { h, options, toast } from "./dom.js";

const ENDED = new Set(["completed", "aborted", "cancelled"]);
const PRIORITIES = ["LowPriority", "HighPriority"];

function describe(err) {
  if (err.status === 422) {
    const problems = Object.entries(err.problems()).map(([loc, msg]) => `${loc || "request"}: ${msg}`);
    if (problems.length) return problems.join("; ");
  }
  return err.message;
}

// Run `call`, then `done`; a refusal goes to `message` (a 401 opens the sign-in dialog instead).
async function command(what, call, message, done) {
  message.textContent = "";
  try {
    await call();
    toast(what);
    await done();
  } catch (err) {
    if (err.status !== 401) {
      message.textContent = describe(err);
      toast(describe(err), "warn");
    }
  }
}

/** The controls of mission `view` (nothing but a line once it has ended); `reload` redraws its page. */
export function missionControls(view, catalog, reload) {
  if (ENDED.has(view.state)) return h("p", { class: "muted", id: "mission-controls" }, `No commands: the mission has ended (${view.state}).`);
  const path = `/missions/${encodeURIComponent(view.mission_id)}`;
  const message = h("p", { class: "error", role: "alert", id: "mission-command-error" });
  const open = view.orders.filter((o) => !view.delivered.includes(o.order_id));
  const current = open.some((o) => o.priority === "HighPriority") ? "HighPriority" : "LowPriority";

  const priority = h("select", { name: "priority", "aria-label": "priority" }, options(PRIORITIES, current));
  const setPriority = h("form", { class: "inline", id: "priority-form" },
    h("label", {}, "Priority of its open orders ", priority), " ",
    h("button", { type: "submit" }, "Set priority"));
  setPriority.addEventListener("submit", (e) => {
    e.preventDefault();
    command(`Priority of ${view.mission_id}: ${priority.value}`, () => api(path, { method: "PATCH", body: { priority: priority.value } }), message, reload);
  });

  const taken = new Set(view.orders.map((o) => o.order_id));
  let n = view.orders.length + 1;
  while (taken.has(`o${n}`)) n += 1;
  const type = h("select", { name: "component_type", "aria-label": "component type" }, options(catalog.component_types));
  const component = h("select", { name: "component", "aria-label": "component" });
  const fill = () => component.replaceChildren(h("option", { value: "" }, "any of this type"),
    ...options(catalog.components.filter((c) => c.type === type.value).map((c) => ({ value: c.name, label: c.location ? `${c.name} (${c.location})` : c.name }))));
  type.addEventListener("change", fill);
  fill();
  const destination = h("select", { name: "destination", "aria-label": "destination" },
    options(catalog.locations.map((l) => ({ value: l.name, label: `${l.name} (${l.kind})` })), catalog.locations.find((l) => l.kind === "workstation")?.name));
  const orderId = h("input", { name: "order_id", value: `o${n}`, size: 6, "aria-label": "order id" });
  const quantity = h("input", { name: "quantity", type: "number", value: "1", min: "0", "aria-label": "quantity" });
  const orderPriority = h("select", { name: "order_priority", "aria-label": "order priority" }, options(PRIORITIES));
  const addOrder = h("form", { class: "inline", id: "order-form" },
    orderId, " ", type, " ", component, " to ", destination, " × ", quantity, " ", orderPriority, " ",
    h("button", { type: "submit" }, "Add order"));
  addOrder.addEventListener("submit", (e) => {
    e.preventDefault();
    const body = { order_id: orderId.value, component_type: type.value, destination: destination.value, quantity: Number(quantity.value), priority: orderPriority.value };
    if (component.value) body.component = component.value;
    command(`Order ${body.order_id} added to ${view.mission_id}`, () => api(`${path}/orders`, { method: "POST", body }), message, reload);
  });

  const reason = h("input", { name: "reason", placeholder: "reason (optional)", "aria-label": "reason" });
  const confirm = h("button", { type: "submit", class: "danger" }, "Confirm cancel");
  const cancel = h("form", { class: "inline", id: "cancel-form", hidden: true }, reason, " ", confirm);
  cancel.addEventListener("submit", (e) => {
    e.preventDefault();
    command(`Mission ${view.mission_id} cancelled`, () => api(`${path}/cancel`, { method: "POST", body: { operator: "console", reason: reason.value } }), message, reload);
  });
  const ask = h("button", { type: "button", onclick: () => { cancel.hidden = false; reason.focus(); } }, "Cancel mission…");

  return h("div", { id: "mission-controls" }, setPriority, h("p", {}, "New order: "), addOrder, h("p", {}, ask, " ", cancel), message);
}

/** A robot panel's service button: take it out of service or return it (which answers its reboot requests). */
export function serviceButton(robot, reload) {
  const message = h("p", { class: "error", role: "alert" });
  const back = !robot.in_service;
  const button = h("button", { type: "button", "data-service": back ? "return" : "remove" }, back ? "Return to service" : "Take out of service");
  button.addEventListener("click", () => command(
    `${robot.robot} ${back ? "returned to service" : "taken out of service"}`,
    () => api(`/robots/${encodeURIComponent(robot.robot)}/service`, { method: "POST", body: { in_service: back, operator: "console" } }),
    message, reload));
  return h("div", {}, button, message);
}

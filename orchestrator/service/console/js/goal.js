// A new goal from the world model's names; the server's 422 messages go beside their fields.
import { api } from "./api.js";
import { h, options, toast } from "./dom.js";


export async function goalPage(main) {
  const cat = await api("/world/catalog");
  const orders = h("div", { class: "orders" });
  const problems = new Map();
  const slot = (loc) => {
    if (!problems.has(loc)) problems.set(loc, h("span", { class: "field-error", role: "alert", "data-error-for": loc }));
    return problems.get(loc);
  };
  const row = (i) => {
    const type = h("select", { name: `orders.${i}.component_type` }, options(cat.component_types));
    const comp = h("select", { name: `orders.${i}.component` });
    const fill = () => comp.replaceChildren(h("option", { value: "" }, "any of this type"), ...options(cat.components.filter((c) => c.type === type.value).map((c) => ({ value: c.name, label: c.location ? `${c.name} (${c.location})` : c.name }))));
    type.addEventListener("change", fill);
    fill();
    const dest = h("select", { name: `orders.${i}.destination` }, options(cat.locations.map((l) => ({ value: l.name, label: `${l.name} (${l.kind})` })), cat.locations.find((l) => l.kind === "workstation")?.name));
    const lab = (text, el) => h("label", {}, text, el, slot(el.name));
    return h("fieldset", { class: "order" }, h("legend", {}, `Order ${i + 1}`),
      lab("Order id", h("input", { name: `orders.${i}.order_id`, value: `o${i + 1}`, required: true })),
      lab("Component type", type), lab("Component", comp), lab("Destination", dest),
      lab("Quantity", h("input", { name: `orders.${i}.quantity`, type: "number", value: "1", min: "0" })),
      lab("Priority", h("select", { name: `orders.${i}.priority` }, options(["LowPriority", "HighPriority"]))),
      lab("Schedule", h("select", { name: `orders.${i}.time_constraint` }, options(["FlexibleSchedule", "TightSchedule"]))));
  };
  orders.append(row(0));
  const general = h("p", { class: "error", role: "alert" });
  const result = h("p");
  const form = h("form", { id: "goal-form", novalidate: true },
    h("label", {}, "Robot", h("select", { name: "robot" }, options([{ value: "", label: "any robot (the fleet chooses)" }, ...cat.robots], cat.robots[0])), slot("robot")),
    h("label", {}, "Mission id (optional)", h("input", { name: "mission_id", placeholder: "generated" }), slot("mission_id")),
    orders, slot("orders"),
    h("p", {}, h("button", { type: "button", onclick: () => orders.append(row(orders.children.length)) }, "Add an order"), " ",
      h("button", { type: "submit", class: "primary" }, "Submit goal")),
    general, result);
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    problems.forEach((el) => (el.textContent = ""));
    general.textContent = result.textContent = "";
    const data = new FormData(form);
    const body = { orders: [] };
    if (data.get("robot")) body.robot = data.get("robot");
    if (data.get("mission_id")) body.mission_id = data.get("mission_id");
    for (let i = 0; i < orders.children.length; i++) {
      const o = { order_id: data.get(`orders.${i}.order_id`), component_type: data.get(`orders.${i}.component_type`), destination: data.get(`orders.${i}.destination`),
        quantity: Number(data.get(`orders.${i}.quantity`)), priority: data.get(`orders.${i}.priority`), time_constraint: data.get(`orders.${i}.time_constraint`) };
      if (data.get(`orders.${i}.component`)) o.component = data.get(`orders.${i}.component`);
      body.orders.push(o);
    }
    try {
      const r = await api("/goals", { method: "POST", body });
      toast(`Mission ${r.mission_id} accepted`);
      result.replaceChildren("Accepted: ", h("a", { href: `#/mission/${encodeURIComponent(r.mission_id)}`, id: "new-mission" }, r.mission_id));
    } catch (err) {
      if (err.status === 422) {
        for (const [loc, msg] of Object.entries(err.problems())) {
          if (problems.has(loc)) problems.get(loc).textContent = msg;
          else general.textContent += `${loc}: ${msg}. `;
        }
      } else if (err.status !== 401) general.textContent = err.message;
    }
  });
  main.append(h("h1", {}, "New goal"), form);
  return {};
}

// The operator inbox (Fig. 14): pending help requests, newest first, with the five answers; an aborted
// mission's request (option "reboot") is answered by returning its robot to service.
import { api } from "./api.js";
import { bus } from "./live.js";
import { fmt, h, toast } from "./dom.js";

const LABELS = { confirm: "Confirm", retry: "Retry", partial: "Partial…", change_destination: "Change destination…", abort: "Abort", reboot: "Return to service…" };

function field(label, value) {
  return [h("dt", {}, label), h("dd", {}, value === null || value === undefined ? "–" : String(value))];
}

function card(r, remove) {
  const extra = h("div", { class: "extra" });
  const problem = h("p", { class: "error", role: "alert" });
  // POST `body` to `path`; done, or refused as someone was first (409), the card goes.
  const post = async (path, body, done, gone) => {
    problem.textContent = "";
    try {
      await api(path, { method: "POST", body });
      toast(done);
      remove(r.request_id);
    } catch (err) {
      if (err.status === 409) {
        toast(gone, "warn");
        remove(r.request_id);
      } else if (err.status === 422) {
        problem.textContent = Object.values(err.problems()).join("; ") || err.message;
      } else if (err.status !== 401) problem.textContent = err.message;
    }
  };
  const send = (answer) => post(`/operator/requests/${encodeURIComponent(r.request_id)}`, { operator: "console", ...answer },
    `Answered ${r.request_id}: ${answer.action}`, "Someone else answered this request already (or its mission ended); it is gone from the inbox.");
  const ask = (action) => {
    extra.replaceChildren();
    if (action === "partial") {
      const qty = h("input", { type: "number", min: "0", max: String(r.quantity ?? 1000), value: String(Math.max(0, (r.quantity ?? 1) - 1)), name: "quantity", "aria-label": "quantity" });
      extra.append(h("label", {}, "Quantity ", qty), h("button", { class: "primary", onclick: () => send({ action, quantity: Number(qty.value) }) }, "Send partial"));
      qty.focus();
    } else if (action === "change_destination") {
      const to = h("select", { name: "destination", "aria-label": "destination" }, (r.destinations || []).map((d) => h("option", { value: d }, d)));
      extra.append(h("label", {}, "Destination ", to), h("button", { class: "primary", onclick: () => send({ action, destination: to.value }) }, "Send"));
    } else if (action === "reboot") {
      const back = () => post(`/robots/${encodeURIComponent(r.robot)}/service`, { in_service: true, operator: "console" },
        `${r.robot} is back in service`, `${r.robot} is in service already; the request is answered.`);
      extra.append(h("span", {}, `Return ${r.robot} to service? `), h("button", { class: "primary", onclick: back }, "Yes, return it"));
    } else if (action === "abort") {
      extra.append(h("span", {}, "Abort the mission? "), h("button", { class: "danger", onclick: () => send({ action, note: "aborted from the console" }) }, "Yes, abort"));
    } else send({ action });
  };
  return h("article", { class: "request", dataset: { request: r.request_id } },
    h("header", {},
      h("strong", {}, r.robot || "robot"), " · ",
      h("a", { href: `#/mission/${encodeURIComponent(r.mission_id)}` }, r.mission_id),
      h("span", { class: "muted" }, ` · ${r.request_id} · t=${fmt(r.sim_time)} s`)),
    h("p", { class: "message" }, r.message),
    h("dl", { class: "fig14" },
      field("Component", r.component), field("Code", r.code), field("Type", r.component_type),
      field("Location", r.location), field("Shelf", r.shelf), field("Parts per box", r.parts_per_box),
      field("Quantity", r.quantity), field("Destination", r.destination), field("Failure", r.failure_kind)),
    h("div", { class: "actions" }, (r.options || []).map((o) => h("button", { class: o === "abort" ? "danger" : "", dataset: { action: o }, onclick: () => ask(o) }, LABELS[o] || o))),
    extra, problem);
}

export async function inboxPage(main) {
  const list = h("div", { class: "requests" });
  main.append(h("h1", {}, "Operator inbox"), h("p", { class: "muted" }, "Robots asking for help, newest first."), list);
  const remove = (id) => {
    list.querySelector(`[data-request="${CSS.escape(id)}"]`)?.remove();
    if (!list.children.length) list.append(h("p", { class: "empty muted" }, "No robot needs help right now."));
  };
  const show = (pending) => {
    const open = new Set(pending.map((r) => r.request_id));
    for (const el of [...list.querySelectorAll("[data-request]")]) if (!open.has(el.dataset.request)) el.remove();
    list.querySelector(".empty")?.remove();
    const shown = new Set([...list.querySelectorAll("[data-request]")].map((el) => el.dataset.request));
    // newest first: insert new ones in order before the ones already shown
    let anchor = list.firstChild;
    for (const r of pending) {
      if (shown.has(r.request_id)) { anchor = list.querySelector(`[data-request="${CSS.escape(r.request_id)}"]`).nextSibling; continue; }
      list.insertBefore(card(r, remove), anchor);
    }
    if (!pending.length) list.replaceChildren(h("p", { class: "empty muted" }, "No robot needs help right now."));
  };
  show(await api("/operator/requests?state=pending"));
  const onInbox = (e) => show(e.detail);
  bus.addEventListener("inbox", onInbox);
  return { stop: () => bus.removeEventListener("inbox", onInbox) };
}

// The fleet map: the scenario's map image, named locations, every robot's pose, heading and planned
// path, live from the event stream's pose frames; a click on a robot opens its panel.
import { api } from "./api.js";
import { bus } from "./live.js";
import { serviceButton } from "./controls.js";
import { fmt, h, svg } from "./dom.js";

export async function mapPage(main) {
  main.append(h("h1", {}, "Fleet map"));
  let frame;
  try { frame = await api("/world/map"); } catch (err) {
    if (err.status === 404) { main.append(h("p", { class: "muted" }, err.message)); return {}; }
    throw err;
  }
  const blob = await (await api("/world/map.png", { raw: true })).blob();
  const url = URL.createObjectURL(blob);
  const { width: W, height: H, resolution: res, origin: [ox, oy] } = frame;
  const px = (x, y) => [(x - ox) / res, H - (y - oy) / res];
  const scale = Math.max(W, H) / 400; // marker size in image pixels, readable at any map size
  const robotsLayer = svg("g", { class: "robots" });
  const pathsLayer = svg("g", { class: "paths" });
  const places = svg("g", { class: "places" }, frame.locations.map((l) => {
    const [x, y] = px(l.x, l.y);
    return svg("g", { class: `place ${l.kind}`, "data-location": l.name },
      svg("rect", { x: x - 4 * scale, y: y - 4 * scale, width: 8 * scale, height: 8 * scale }),
      svg("text", { x: x + 6 * scale, y: y - 6 * scale, "font-size": 11 * scale }, l.name));
  }));
  const map = svg("svg", { class: "map", viewBox: `0 0 ${W} ${H}`, preserveAspectRatio: "xMidYMid meet", role: "img", "aria-label": "fleet map" },
    svg("image", { href: url, x: 0, y: 0, width: W, height: H }), places, pathsLayer, robotsLayer);
  const clock = h("span", { id: "sim-time" }, "–");
  const panel = h("aside", { class: "panel robot-panel", hidden: true });
  main.append(h("p", { class: "muted" }, "Sim time ", clock, " s"), h("div", { class: "map-wrap" }, h("div", { class: "map-box" }, map), panel));

  const markers = new Map();
  let selected = null;
  const marker = (name) => {
    let m = markers.get(name);
    if (!m) {
      const body = svg("polygon", { points: `${9 * scale},0 ${-6 * scale},${-6 * scale} ${-3 * scale},0 ${-6 * scale},${6 * scale}` });
      const label = svg("text", { x: 8 * scale, y: 14 * scale, "font-size": 12 * scale }, name);
      const g = svg("g", { class: "robot", "data-robot": name, tabindex: "0" }, svg("title", {}, name), svg("g", { class: "heading" }, body), label);
      g.addEventListener("click", () => showPanel(name));
      g.addEventListener("keydown", (e) => { if (e.key === "Enter") showPanel(name); });
      const path = svg("polyline", { class: "path", "data-path-of": name });
      robotsLayer.append(g);
      pathsLayer.append(path);
      m = { g, path, heading: g.querySelector(".heading") };
      markers.set(name, m);
    }
    return m;
  };
  const place = (name, pose) => {
    if (!pose || pose.x === null || pose.x === undefined) return;
    const m = marker(name);
    const [x, y] = px(pose.x, pose.y);
    m.g.setAttribute("transform", `translate(${x.toFixed(1)},${y.toFixed(1)})`);
    m.g.dataset.x = pose.x;
    m.g.dataset.y = pose.y;
    m.g.classList.toggle("busy", !!pose.action);
    m.heading.setAttribute("transform", `rotate(${(-(pose.theta || 0) * 180) / Math.PI})`);
    if (pose.path !== undefined) m.path.setAttribute("points", (pose.path || []).map(([a, b]) => px(a, b).map((v) => v.toFixed(1)).join(",")).join(" "));
  };
  const waitingText = (w) => !w ? "–" : w.spot ? `${w.name} to leave ${w.spot}` : `${w.kind} ${w.name} in the way`;
  async function showPanel(name) {
    selected = name;
    const r = await api(`/robots/${encodeURIComponent(name)}`);
    panel.hidden = false;
    panel.replaceChildren(h("h2", {}, r.robot), h("dl", {},
      h("dt", {}, "State"), h("dd", {}, r.state),
      h("dt", {}, "Battery"), h("dd", {}, r.battery === null ? "–" : `${Math.round(r.battery * 100)} %`),
      h("dt", {}, "Action"), h("dd", {}, r.action || "–"),
      h("dt", {}, "Waiting for"), h("dd", {}, waitingText(r.waiting_for)),
      h("dt", {}, "Mission"), h("dd", {}, r.mission ? h("a", { href: `#/mission/${encodeURIComponent(r.mission)}` }, r.mission) : "–"),
      h("dt", {}, "In service"), h("dd", {}, r.in_service ? "yes" : `no (${r.status})`),
      h("dt", {}, "Pose"), h("dd", {}, r.pose ? `${fmt(r.pose.x, 2)}, ${fmt(r.pose.y, 2)} m, ${fmt(((r.pose.theta || 0) * 180) / Math.PI, 0)}°` : "–")),
      serviceButton(r, () => showPanel(name)),
      h("button", { onclick: () => { panel.hidden = true; selected = null; } }, "Close"));
  }
  for (const r of await api("/robots")) place(r.robot, { ...r.pose, action: r.action });
  const world = await api("/world");
  clock.textContent = fmt(world.sim_time);
  let lastPanel = 0;
  const onPoses = (e) => {
    clock.textContent = fmt(e.detail.sim_time);
    for (const [name, pose] of Object.entries(e.detail.robots)) place(name, pose);
    if (selected && performance.now() - lastPanel > 1000) { lastPanel = performance.now(); showPanel(selected); }
  };
  bus.addEventListener("poses", onPoses);
  return { stop: () => { bus.removeEventListener("poses", onPoses); URL.revokeObjectURL(url); } };
}

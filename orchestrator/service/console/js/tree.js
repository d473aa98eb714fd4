// The behavior tree of a mission drawn from its recorded transitions (TreeTicked), each node
// coloured by its last recorded status other than IDLE (a finished tree halts back to IDLE).
import { svg } from "./dom.js";

export function treeStatuses(events) {
  const nodes = new Map(); // path -> {last, current}
  const order = [];
  for (const e of events) {
    if (e.event_type !== "TreeTicked") continue;
    for (const [path, , to] of e.payload.transitions || []) {
      let n = nodes.get(path);
      if (!n) { n = { last: "IDLE", current: "IDLE" }; nodes.set(path, n); order.push(path); }
      n.current = to;
      if (to !== "IDLE") n.last = to;
    }
  }
  return { nodes, order };
}

function hierarchy({ nodes, order }) {
  const root = { name: "", path: "", children: [] };
  const index = new Map([["", root]]);
  for (const path of order) {
    const parts = path.split("/");
    for (let i = 1; i <= parts.length; i++) {
      const p = parts.slice(0, i).join("/");
      if (index.has(p)) continue;
      const node = { name: parts[i - 1], path: p, children: [], status: nodes.get(p) };
      index.get(parts.slice(0, i - 1).join("/")).children.push(node);
      index.set(p, node);
    }
  }
  return root.children.length === 1 ? root.children[0] : root;
}

export function drawTree(events) {
  const statuses = treeStatuses(events);
  if (!statuses.order.length) return null;
  const root = window.d3.hierarchy(hierarchy(statuses));
  const dx = 24, dy = 150;
  window.d3.tree().nodeSize([dx, dy])(root);
  let x0 = Infinity, x1 = -Infinity;
  root.each((d) => { x0 = Math.min(x0, d.x); x1 = Math.max(x1, d.x); });
  const width = (root.height + 1) * dy + 40, height = x1 - x0 + dx * 2;
  const g = svg("g", { transform: `translate(12,${dx - x0})` });
  for (const link of root.links()) {
    g.append(svg("path", { class: "link", d: `M${link.source.y},${link.source.x}C${(link.source.y + link.target.y) / 2},${link.source.x} ${(link.source.y + link.target.y) / 2},${link.target.x} ${link.target.y},${link.target.x}` }));
  }
  for (const d of root.descendants()) {
    // A path prefix no transition names (the tree's own name) takes its one child's status.
    const s = d.data.status || d.children?.[0]?.data.status || { last: "IDLE", current: "IDLE" };
    const node = svg("g", { class: `node s-${s.last.toLowerCase()}`, transform: `translate(${d.y},${d.x})`, "data-path": d.data.path, "data-status": s.last, "data-current": s.current },
      svg("title", {}, `${d.data.path}\nlast status ${s.last}; now ${s.current}`),
      svg("circle", { r: 6 }),
      svg("text", { x: 9, dy: "0.32em" }, d.data.name));
    g.append(node);
  }
  return svg("svg", { class: "bt", width, height, viewBox: `0 0 ${width} ${height}`, role: "img", "aria-label": "behavior tree" }, g);
}

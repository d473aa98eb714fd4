// The daemon's live event stream (SSE) read with fetch, so the bearer token goes in a header;
// on a drop it reconnects with Last-Event-ID and carries on after the last event it saw.
import { authHeaders } from "./api.js";

export const bus = new EventTarget();
let lastId = null;
let running = false;

export const lastEventId = () => lastId;

function dispatch(frame, setState) {
  let id = null, type = "message", data = "";
  for (const line of frame.split("\n")) {
    if (line.startsWith(":")) continue;
    const at = line.indexOf(":");
    const field = at < 0 ? line : line.slice(0, at);
    const value = at < 0 ? "" : line.slice(at + 1).replace(/^ /, "");
    if (field === "id") id = value;
    else if (field === "event") type = value;
    else if (field === "data") data += (data ? "\n" : "") + value;
  }
  if (!data) return;
  const detail = JSON.parse(data);
  if (type === "poses") {
    bus.dispatchEvent(new CustomEvent("poses", { detail }));
    return;
  }
  if (id !== null) lastId = id;
  setState("live");
  bus.dispatchEvent(new CustomEvent("log", { detail }));
}

export async function startLive(setState) {
  if (running) return;
  running = true;
  let from = null;
  try {
    from = (await (await fetch("/healthz")).json()).log_position + 1;
  } catch { from = 1; }
  for (;;) {
    try {
      const headers = authHeaders({ Accept: "text/event-stream" });
      if (lastId !== null) headers["Last-Event-ID"] = lastId;
      const url = lastId !== null ? "/events/stream" : `/events/stream?from=${from}`;
      const r = await fetch(url, { headers, cache: "no-store" });
      if (r.status === 401) { setState("signed out"); await sleep(2000); continue; }
      if (!r.ok || !r.body) throw new Error(`HTTP ${r.status}`);
      setState("live");
      bus.dispatchEvent(new CustomEvent("reconnected"));
      const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
      let buffer = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buffer += value;
        let cut;
        while ((cut = buffer.indexOf("\n\n")) >= 0) {
          dispatch(buffer.slice(0, cut), setState);
          buffer = buffer.slice(cut + 2);
        }
      }
    } catch { /* dropped: reconnect below */ }
    setState("reconnecting…");
    await sleep(1000);
  }
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Run f at most every `ms` while events keep coming (trailing call included).
export function debounce(f, ms = 250) {
  let timer = null;
  return (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => f(...args), ms);
  };
}

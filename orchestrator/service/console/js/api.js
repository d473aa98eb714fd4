// Calls to the daemon's HTTP API with the stored bearer token; a 401 opens the sign-in dialog.
const KEY = "amrorch.token";

export class ApiError extends Error {
  constructor(status, body) {
    super(typeof body?.detail === "string" ? body.detail : `HTTP ${status}`);
    this.status = status;
    this.body = body;
  }
  // FastAPI's 422 body: [{loc, msg}], as "dotted.loc" -> message.
  problems() {
    const out = {};
    if (Array.isArray(this.body?.detail)) {
      for (const d of this.body.detail) out[d.loc.filter((p) => p !== "body").join(".")] = d.msg;
    }
    return out;
  }
}

export const token = () => localStorage.getItem(KEY) || "";
export const setToken = (t) => (t ? localStorage.setItem(KEY, t) : localStorage.removeItem(KEY));

export function authHeaders(extra = {}) {
  const h = { ...extra };
  if (token()) h.Authorization = `Bearer ${token()}`;
  return h;
}

let onUnauthorized = () => {};
export const whenUnauthorized = (f) => (onUnauthorized = f);

export async function api(path, { method = "GET", body, headers = {}, raw = false } = {}) {
  const h = authHeaders(headers);
  if (body !== undefined) h["Content-Type"] = "application/json";
  const r = await fetch(path, { method, headers: h, body: body === undefined ? undefined : JSON.stringify(body) });
  if (r.status === 401) {
    onUnauthorized();
    throw new ApiError(401, { detail: "sign in needed" });
  }
  if (raw) {
    if (!r.ok) throw new ApiError(r.status, { detail: await r.text() });
    return r;
  }
  const text = await r.text();
  let data = text;
  try { data = JSON.parse(text); } catch { /* plain text */ }
  if (!r.ok) throw new ApiError(r.status, data);
  return data;
}

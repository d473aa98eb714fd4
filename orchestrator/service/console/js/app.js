// The console's shell: sign-in, the live stream, the inbox badge and sound, and the page router.
import { api, setToken, token, whenUnauthorized } from "./api.js";
import { bus, debounce, startLive } from "./live.js";
import { inboxPage } from "./inbox.js";
import { missionsPage } from "./missions.js";
import { missionPage } from "./mission.js";
import { mapPage } from "./map.js";
import { goalPage } from "./goal.js";
import { historyPage } from "./history.js";

const main = document.getElementById("main");
const pages = { inbox: inboxPage, missions: missionsPage, mission: missionPage, map: mapPage, goal: goalPage, history: historyPage };
let current = null;

async function route() {
  const [, name = "inbox", ...rest] = (location.hash || "#/inbox").split("/");
  const page = pages[name] || inboxPage;
  current?.stop?.();
  main.replaceChildren();
  document.querySelectorAll("[data-nav]").forEach((a) => a.classList.toggle("active", a.dataset.nav === name || (name === "mission" && a.dataset.nav === "missions")));
  try {
    current = await page(main, ...rest.map(decodeURIComponent));
  } catch (err) {
    if (err.status !== 401) main.replaceChildren(Object.assign(document.createElement("p"), { className: "error", textContent: String(err.message || err) }));
  }
}

// -- sign in ---------------------------------------------------------------------------
const dialog = document.getElementById("login");
whenUnauthorized(() => {
  if (!dialog.open) dialog.showModal();
  document.getElementById("logout").hidden = true;
});
document.getElementById("login-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const given = document.getElementById("token-input").value.trim();
  setToken(given);
  const r = await fetch("/world", { headers: { Authorization: `Bearer ${given}` } });
  if (r.status === 401) {
    document.getElementById("login-error").textContent = "That token is not the daemon's; try again.";
    setToken("");
    return;
  }
  document.getElementById("login-error").textContent = "";
  dialog.close();
  document.getElementById("logout").hidden = false;
  refreshBadge();
  route();
});
document.getElementById("logout").addEventListener("click", () => { setToken(""); location.reload(); });
document.getElementById("logout").hidden = !token();

// -- the inbox badge and its sound ------------------------------------------------------
const seen = new Set();
let primed = false;
function chime() {
  try {
    const ctx = chime.ctx || (chime.ctx = new AudioContext());
    const osc = ctx.createOscillator(), gain = ctx.createGain();
    osc.frequency.value = 880;
    gain.gain.setValueAtTime(0.2, ctx.currentTime);
    gain.gain.exponentialRampToValueAtTime(0.001, ctx.currentTime + 0.4);
    osc.connect(gain).connect(ctx.destination);
    osc.start();
    osc.stop(ctx.currentTime + 0.4);
  } catch { /* no audio device: the badge still says it */ }
}
export async function refreshBadge() {
  let pending;
  try { pending = await api("/operator/requests?state=pending"); } catch { return; }
  const badge = document.getElementById("badge");
  badge.textContent = String(pending.length);
  badge.hidden = pending.length === 0;
  const fresh = pending.filter((r) => !seen.has(r.request_id));
  pending.forEach((r) => seen.add(r.request_id));
  if (primed && fresh.length) {
    chime();
    badge.classList.remove("pulse");
    void badge.offsetWidth;
    badge.classList.add("pulse");
    document.title = `(${pending.length}) amrorch console`;
  } else if (!pending.length) document.title = "amrorch console";
  primed = true;
  bus.dispatchEvent(new CustomEvent("inbox", { detail: pending }));
}
const INBOX_EVENTS = new Set(["HelpRequested", "OperatorResponded", "HelpTimedOut", "MissionCompleted", "MissionAborted"]);
const badgeSoon = debounce(refreshBadge, 50);
bus.addEventListener("log", (e) => { if (INBOX_EVENTS.has(e.detail.event_type)) badgeSoon(); });
bus.addEventListener("reconnected", badgeSoon);

const live = document.getElementById("live");
startLive((state) => { live.textContent = state; live.dataset.state = state; });
window.addEventListener("hashchange", route);
refreshBadge();
route();

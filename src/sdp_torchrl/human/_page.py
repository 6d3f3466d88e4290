"""The labelling page: one self-contained HTML document, usable with the keyboard alone."""

from __future__ import annotations

# Keys (Appendix, Human Subject Study Details: keyboard input moves from one clip to the
# next, either clip can be replayed, then a key gives the preference):
#   Space / n: next clip   r: replay   ← first better   → second better   ↓ equal   s: skip
PAGE_HTML = r"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="referrer" content="no-referrer">
<title>Which clip is better?</title>
<style>
 body{font-family:system-ui,sans-serif;max-width:60rem;margin:1.5rem auto;padding:0 1rem;color:#222}
 .hidden{display:none!important} #clips{display:flex;gap:1rem;justify-content:center;margin:1rem 0}
 figure{margin:0;text-align:center} video{width:min(420px,90vw);background:#000;border:4px solid #ccc}
 video.current{border-color:#2a6fdb} #progress{font-weight:600} #status{min-height:1.5em;color:#a33}
 kbd{border:1px solid #999;border-radius:3px;padding:0 .3em;background:#f5f5f5}
 .keys{color:#555} .practice{background:#fff6d6;padding:.2em .5em}
</style></head>
<body>
<section id="screen-start">
 <h1>Which clip is better?</h1>
 <h2>Instructions</h2><ol id="instructions"></ol>
 <h2>Advice</h2><ol id="advice"></ol>
 <p class="keys"><kbd>Space</kbd> next clip &middot; <kbd>r</kbd> replay &middot;
  <kbd>&larr;</kbd> first clip better &middot; <kbd>&rarr;</kbd> second clip better &middot;
  <kbd>&darr;</kbd> equally preferable &middot; <kbd>s</kbd> skip (cannot tell) &middot;
  <kbd>h</kbd> show these instructions again</p>
 <p id="start-hint"><strong>Press <kbd>Enter</kbd> to begin.</strong></p>
</section>
<section id="screen-query" class="hidden">
 <p id="progress"></p>
 <div id="clips">
  <figure id="fig0"><video id="v0" muted playsinline preload="auto"></video><figcaption>Clip 1</figcaption></figure>
  <figure id="fig1"><video id="v1" muted playsinline preload="auto"></video><figcaption>Clip 2</figcaption></figure>
 </div>
 <p id="clip-label"></p>
 <p class="keys"><kbd>Space</kbd> next clip &middot; <kbd>r</kbd> replay &middot;
  <kbd>&larr;</kbd> first better &middot; <kbd>&rarr;</kbd> second better &middot;
  <kbd>&darr;</kbd> equal &middot; <kbd>s</kbd> skip &middot; <kbd>h</kbd> instructions</p>
</section>
<section id="screen-wait" class="hidden"><h2 id="wait-title">Thank you!</h2>
 <p id="wait-text">The agent is training on your answers. New clips appear here by
 themselves; keep this page open.</p></section>
<p id="status" role="status" aria-live="polite"></p>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
const $ = id => document.getElementById(id);
let st = null, offset = 0, mode = "start", queue = [], idx = 0, clip = 0, seen2 = false;
let busy = false, practice = false, shownAt = 0, pollTimer = null, queueFrom = null;
// The server goes away between the study's two runs and while a crashed run restarts: the
// page then says so and keeps polling, and picks up the next session by itself.
const UNREACHABLE = "Server unreachable, retrying\u2026";
const WATCH2 = "Please watch clip 2 first (Space).";

async function api(path, body) {
  const init = {headers: {"X-Token": token}};
  if (body !== undefined) {
    init.method = "POST"; init.body = JSON.stringify(body);
    init.headers["Content-Type"] = "application/json";
  }
  let r;
  try { r = await fetch(path, init); } catch (e) { return {status: 0, data: {error: "server unreachable"}}; }
  let data = {}; try { data = await r.json(); } catch (e) {}
  return {status: r.status, data};
}
async function refresh() {
  const r = await api("/api/state");
  if (r.status === 0) { $("status").textContent = UNREACHABLE; return null; }
  if (r.status !== 200) { $("status").textContent = "Error " + r.status + ": " + (r.data.error || ""); return null; }
  if ($("status").textContent === UNREACHABLE) $("status").textContent = "";
  st = r.data; offset = st.server_time - Date.now() / 1000;
  fill("instructions", st.instructions); fill("advice", st.advice);
  if (st.layout === "side_by_side") document.body.classList.add("side");
  return st;
}
function fill(id, items) { const el = $(id); el.innerHTML = "";
  for (const t of items) { const li = document.createElement("li"); li.textContent = t; el.appendChild(li); } }
function show(screen) { for (const s of ["start", "query", "wait"]) $("screen-" + s).classList.toggle("hidden", s !== screen); }
function fmt(s) { s = Math.max(0, Math.floor(s)); return Math.floor(s / 60) + ":" + String(s % 60).padStart(2, "0"); }
function progress() {
  if (mode !== "query" || idx >= queue.length) return;
  const q = queue[idx];
  if (practice) { $("progress").innerHTML = '<span class="practice">Practice round</span> pair ' + (idx + 1) + " of " + queue.length + " (these answers are not used)"; return; }
  const done = st.queries.length - queue.length + idx;
  const spent = Date.now() / 1000 + offset - st.session_started;
  $("progress").textContent = "Query " + (done + 1) + " of " + st.queries.length + " \u00b7 session " + st.session + " \u00b7 time spent " + fmt(spent);
}
setInterval(progress, 1000);
function side() { return st && st.layout === "side_by_side"; }
function setClip(k) {
  clip = k; if (k === 1) seen2 = true;
  if (seen2 && $("status").textContent === WATCH2) $("status").textContent = "";
  for (const j of [0, 1]) {
    $("fig" + j).classList.toggle("hidden", !side() && j !== k);
    $("v" + j).classList.toggle("current", side() || j === k);
  }
  play(side() ? [0, 1] : [k]);
  $("clip-label").textContent = side() ? "Both clips play side by side." :
    (k === 0 ? "Clip 1 of 2. Press Space for clip 2." : "Clip 2 of 2. Press Space to see clip 1 again, or answer.");
}
function play(which) { for (const j of which) { const v = $("v" + j); v.currentTime = 0; v.play().catch(() => {}); } }
function showItem() {
  const q = queue[idx];
  $("v0").src = q.clips[0]; $("v1").src = q.clips[1];
  seen2 = side(); shownAt = performance.now(); busy = false; $("status").textContent = "";
  setClip(0); progress();
}
async function begin() {
  if (!await refresh()) return waitScreen();  // unreachable: wait, polling
  if (!st.practice_done && st.practice.length) { practice = true; queue = st.practice; }
  else {
    practice = false; queue = st.queries.filter(q => !q.answered); queueFrom = st.session_started;
    if (st.phase !== "labelling" || !queue.length) return waitScreen();
  }
  idx = 0; mode = "query"; show("query"); showItem();
}
function waitScreen() {
  mode = "wait"; show("wait");
  $("wait-title").textContent = st && st.phase === "preparing" ? "Preparing clips\u2026" : "Thank you!";
  clearTimeout(pollTimer);
  pollTimer = setTimeout(async () => {
    const now = await refresh();
    if (now && now.phase === "labelling" && now.queries.some(q => !q.answered)) begin(); else waitScreen();
  }, 1000);
}
async function next() {
  idx += 1;
  if (idx < queue.length) return showItem();
  if (practice) {
    await api("/api/practice_done", {});
    $("status").textContent = "Practice done. The real queries start now.";
    return begin();
  }
  waitScreen();  // every query of the session is answered: the done screen, polling
}
async function answer(choice) {
  if (busy) return;  // a second key press while the first is in flight
  if (!seen2) { $("status").textContent = WATCH2; return; }
  busy = true;
  const q = queue[idx];
  if (practice) return next();
  const r = await api("/api/answer", {query_id: q.id, choice: choice, time_taken_s: (performance.now() - shownAt) / 1000});
  if (r.status === 200 || r.status === 409) return next();  // 409: it was recorded already
  // Unreachable, or the session is gone (404): wait for the server and ask it again what
  // is unanswered (an answer that did not arrive is shown again).
  if (r.status === 0 || r.status === 404) { busy = false; return waitScreen(); }
  $("status").textContent = "Not recorded (" + r.status + "): " + (r.data.error || "") + ". Try again.";
  busy = false;
}
document.addEventListener("keydown", ev => {
  if (ev.repeat || ev.altKey || ev.ctrlKey || ev.metaKey) return;
  const k = ev.key;
  if (k === "h" || k === "H") { if (mode === "query") { show($("screen-start").classList.contains("hidden") ? "start" : "query"); } return; }
  if (mode === "start") { if (k === "Enter") { ev.preventDefault(); begin(); } return; }
  if (mode !== "query") return;
  if (!$("screen-start").classList.contains("hidden")) { if (k === "Enter" || k === "Escape") show("query"); return; }
  if (k === " " || k === "n") { ev.preventDefault(); if (!side()) setClip(1 - clip); }
  else if (k === "r") play(side() ? [0, 1] : [clip]);
  else if (k === "ArrowLeft") { ev.preventDefault(); answer("first"); }
  else if (k === "ArrowRight") { ev.preventDefault(); answer("second"); }
  else if (k === "ArrowDown") { ev.preventDefault(); answer("equal"); }
  else if (k === "s") answer("skip");
});
// While a query is shown, check on the server too: say when it is gone, and when a restarted
// run serves its session anew, show that session's unanswered queries.
setInterval(async () => {
  if (mode !== "query" || busy) return;
  const now = await refresh();
  if (now && mode === "query" && !busy && !practice && now.session_started !== queueFrom) begin();
}, 2000);
function boot() { refresh().then(now => { if (!now && mode === "start") setTimeout(boot, 1000); }); }
boot();
</script></body></html>
"""

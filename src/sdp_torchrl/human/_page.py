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
 .keys{color:#555} .practice{background:#fff6d6;padding:.2em .5em} fieldset{margin:0 0 1rem}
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
<section id="screen-done" class="hidden"><h2>All done. Thank you!</h2>
 <p>You have answered every query of this study; nothing more will appear here. You may
 close this page.</p>
 <p id="survey-intro" class="hidden">One more thing, if you like: a short optional survey.
 Every question has a "prefer not to say" answer, and your answers are stored apart from
 your labels, under your pseudonym only.</p>
 <form id="survey" class="hidden"></form>
 <p id="survey-status" role="status" aria-live="polite"></p></section>
<p id="status" role="status" aria-live="polite"></p>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
const $ = id => document.getElementById(id);
let st = null, offset = 0, mode = "start", queue = [], idx = 0, clip = 0, seen2 = false;
let played = [false, false], busy = false, practice = false, shownAt = 0, pollTimer = null;
let queueFrom = null, firstShown = null, serverNonce = null;
// The server goes away between the study's two runs and while a crashed run restarts: the
// page then says so and keeps polling, and picks up the next session by itself.
const UNREACHABLE = "Server unreachable, retrying\u2026";
// Another program may take the port meanwhile: the page sends it neither the token nor an
// answer, since it cannot prove that it holds the token.
const UNPROVEN = "The program at this address cannot prove it is the study's server, so " +
  "nothing is sent to it (if the link has changed, open the new one). Retrying\u2026";
const WATCH2 = "Please watch clip 2 first (Space).";
const WATCHBOTH = "Please let both clips play to the end once.";

// HMAC-SHA256 in plain JavaScript: crypto.subtle exists only in secure contexts, and a
// page served over http to another machine (host=0.0.0.0) is not one.
const K = [0x428a2f98,0x71374491,0xb5c0fbcf,0xe9b5dba5,0x3956c25b,0x59f111f1,0x923f82a4,
  0xab1c5ed5,0xd807aa98,0x12835b01,0x243185be,0x550c7dc3,0x72be5d74,0x80deb1fe,0x9bdc06a7,
  0xc19bf174,0xe49b69c1,0xefbe4786,0x0fc19dc6,0x240ca1cc,0x2de92c6f,0x4a7484aa,0x5cb0a9dc,
  0x76f988da,0x983e5152,0xa831c66d,0xb00327c8,0xbf597fc7,0xc6e00bf3,0xd5a79147,0x06ca6351,
  0x14292967,0x27b70a85,0x2e1b2138,0x4d2c6dfc,0x53380d13,0x650a7354,0x766a0abb,0x81c2c92e,
  0x92722c85,0xa2bfe8a1,0xa81a664b,0xc24b8b70,0xc76c51a3,0xd192e819,0xd6990624,0xf40e3585,
  0x106aa070,0x19a4c116,0x1e376c08,0x2748774c,0x34b0bcb5,0x391c0cb3,0x4ed8aa4a,0x5b9cca4f,
  0x682e6ff3,0x748f82ee,0x78a5636f,0x84c87814,0x8cc70208,0x90befffa,0xa4506ceb,0xbef9a3f7,
  0xc67178f2];
const ror = (x, n) => (x >>> n) | (x << (32 - n));
function sha256(data) {
  const n = ((data.length + 72) >> 6) << 6, m = new Uint8Array(n);
  m.set(data); m[data.length] = 0x80;
  const dv = new DataView(m.buffer);
  dv.setUint32(n - 8, Math.floor(data.length / 0x20000000)); dv.setUint32(n - 4, data.length * 8);
  const h = [0x6a09e667,0xbb67ae85,0x3c6ef372,0xa54ff53a,0x510e527f,0x9b05688c,0x1f83d9ab,0x5be0cd19];
  const w = new Int32Array(64);
  for (let o = 0; o < n; o += 64) {
    for (let i = 0; i < 16; i++) w[i] = dv.getInt32(o + 4 * i);
    for (let i = 16; i < 64; i++) {
      const a = w[i - 15], b = w[i - 2];
      w[i] = w[i - 16] + (ror(a, 7) ^ ror(a, 18) ^ (a >>> 3)) + w[i - 7] + (ror(b, 17) ^ ror(b, 19) ^ (b >>> 10));
    }
    let [A, B, C, D, E, F, G, H] = h;
    for (let i = 0; i < 64; i++) {
      const t1 = (H + (ror(E, 6) ^ ror(E, 11) ^ ror(E, 25)) + ((E & F) ^ (~E & G)) + K[i] + w[i]) | 0;
      const t2 = ((ror(A, 2) ^ ror(A, 13) ^ ror(A, 22)) + ((A & B) ^ (A & C) ^ (B & C))) | 0;
      H = G; G = F; F = E; E = (D + t1) | 0; D = C; C = B; B = A; A = (t1 + t2) | 0;
    }
    [A, B, C, D, E, F, G, H].forEach((x, i) => { h[i] = (h[i] + x) | 0; });
  }
  const out = new Uint8Array(32), ov = new DataView(out.buffer);
  h.forEach((x, i) => ov.setInt32(4 * i, x));
  return out;
}
function concat(a, b) { const c = new Uint8Array(a.length + b.length); c.set(a); c.set(b, a.length); return c; }
const hex = bytes => Array.from(bytes, b => b.toString(16).padStart(2, "0")).join("");
const utf8 = new TextEncoder();
let key = utf8.encode(token);
if (key.length > 64) key = sha256(key);
const pad = new Uint8Array(64); pad.set(key);
const inner = pad.map(b => b ^ 0x36), outer = pad.map(b => b ^ 0x5c);
function sign(...parts) { return hex(sha256(concat(outer, sha256(concat(inner, utf8.encode(parts.join("\n"))))))); }
function nonce() { const a = new Uint8Array(16); crypto.getRandomValues(a); return hex(a); }

// A request that gets no reply in 10 s counts as unreachable: a program on the port that
// accepts connections and never answers must not freeze the page's polling for good.
function timed(init) { return {...init, signal: AbortSignal.timeout(10000)}; }
// The server proves it holds the token (an HMAC of a fresh nonce) before anything else is
// sent; every request is then signed, never carrying the token, and so is every reply.
async function hello() {
  serverNonce = null;
  const c = nonce();
  let r, d = {};
  try { r = await fetch("/api/hello?c=" + c, timed({cache: "no-store"})); } catch (e) { return 0; }
  try { d = await r.json(); } catch (e) {}
  if (r.status !== 200 || typeof d.server_nonce !== "string" || d.proof !== sign("srv", c, d.server_nonce)) return -1;
  serverNonce = d.server_nonce;
  return 200;
}
// {status, data}: status 0 = unreachable, -1 = not the study's server.
async function api(path, body, again = true) {
  if (!serverNonce) { const h = await hello(); if (h !== 200) return {status: h, data: {}}; }
  const c = nonce(), method = body === undefined ? "GET" : "POST";
  const raw = body === undefined ? "" : JSON.stringify(body);
  const init = {method, cache: "no-store", headers: {"X-Auth": serverNonce + "." + c + "." + sign("req", serverNonce, method, path, c, raw)}};
  if (body !== undefined) { init.body = raw; init.headers["Content-Type"] = "application/json"; }
  let r, text;
  try { r = await fetch(path, timed(init)); text = await r.text(); } catch (e) { serverNonce = null; return {status: 0, data: {}}; }
  if (r.headers.get("X-Proof") !== sign("res", c, String(r.status), text)) { serverNonce = null; return {status: -1, data: {}}; }
  let data = {}; try { data = JSON.parse(text); } catch (e) {}
  // 401: signed for a server that has stopped since (a restart): prove the new one, once.
  if (r.status === 401) { serverNonce = null; return again ? api(path, body, false) : {status: -1, data}; }
  return {status: r.status, data};
}
function say(text) { $("status").textContent = text; }
async function refresh() {
  const r = await api("/api/state");
  if (r.status === 0) { say(UNREACHABLE); return null; }
  if (r.status === -1) { say(UNPROVEN); return null; }
  if (r.status !== 200) { say("Error " + r.status + ": " + (r.data.error || "")); return null; }
  if ([UNREACHABLE, UNPROVEN].includes($("status").textContent)) say("");
  st = r.data; offset = st.server_time - Date.now() / 1000;
  fill("instructions", st.instructions); fill("advice", st.advice);
  if (st.layout === "side_by_side") document.body.classList.add("side");
  return st;
}
function fill(id, items) { const el = $(id); el.innerHTML = "";
  for (const t of items) { const li = document.createElement("li"); li.textContent = t; el.appendChild(li); } }
function show(screen) { for (const s of ["start", "query", "wait", "done"]) $("screen-" + s).classList.toggle("hidden", s !== screen); }
function fmt(s) { s = Math.max(0, Math.floor(s)); return Math.floor(s / 60) + ":" + String(s % 60).padStart(2, "0"); }
function overall() {  // "session 2 of 6 · labels 8 of 48 · part 1 of 2", as far as known
  const out = [], p = st && st.progress;
  if (p) out.push("session " + p.session + " of " + Math.max(p.sessions, p.session), "labels " + p.labels + " of " + p.budget);
  else if (st && st.session) out.push("session " + st.session);
  if (st && st.part) out.push("part " + st.part[0] + " of " + st.part[1]);
  return out;
}
function progress() {
  if (mode !== "query" || idx >= queue.length) return;
  if (practice) { $("progress").innerHTML = '<span class="practice">Practice round</span> pair ' + (idx + 1) + " of " + queue.length + " (these answers are not used)"; return; }
  // The query's place in the whole session: queries answered before a restart count.
  const done = st.queries.length - queue.length + idx;
  // The session's clock starts at its first clip shown, not when it opened.
  const since = st.session_first_shown !== null ? Date.now() / 1000 + offset - st.session_first_shown : (performance.now() - firstShown) / 1000;
  $("progress").textContent = ["Query " + (done + 1) + " of " + st.queries.length, ...overall(), "time spent " + fmt(since)].join(" \u00b7 ");
}
setInterval(progress, 1000);
function side() { return st && st.layout === "side_by_side"; }
function setClip(k) {
  clip = k; if (k === 1) seen2 = true;
  if (seen2 && $("status").textContent === WATCH2) say("");
  for (const j of [0, 1]) {
    $("fig" + j).classList.toggle("hidden", !side() && j !== k);
    $("v" + j).classList.toggle("current", side() || j === k);
  }
  play(side() ? [0, 1] : [k]);
  $("clip-label").textContent = side() ? "Both clips play side by side." :
    (k === 0 ? "Clip 1 of 2. Press Space for clip 2." : "Clip 2 of 2. Press Space to see clip 1 again, or answer.");
}
function play(which) { for (const j of which) { const v = $("v" + j); v.currentTime = 0; v.play().catch(() => {}); } }
for (const j of [0, 1]) $("v" + j).addEventListener("ended", () => {
  played[j] = true;
  if (played[0] && played[1] && $("status").textContent === WATCHBOTH) say("");
});
function showItem() {
  const q = queue[idx];
  played = [false, false];
  $("v0").src = q.clips[0]; $("v1").src = q.clips[1];
  seen2 = side(); shownAt = performance.now(); busy = false; say("");
  if (firstShown === null) firstShown = shownAt;
  setClip(0); progress();
}
async function begin() {
  if (!await refresh()) return waitScreen();  // unreachable: wait, polling
  if (st.phase === "done") return doneScreen();
  if (!st.practice_done && st.practice.length) { practice = true; queue = st.practice; }
  else {
    practice = false; queue = st.queries.filter(q => !q.answered);
    if (queueFrom !== st.session_started) firstShown = null;
    queueFrom = st.session_started;
    if (st.phase !== "labelling" || !queue.length) return waitScreen();
  }
  idx = 0; mode = "query"; show("query"); showItem();
}
function waitText() {
  if (st && st.phase === "preparing") return ["Preparing clips\u2026", "The next clips are being made; they appear here by themselves."];
  if (st && st.phase === "between") return ["Thank you!", "Part " + st.part[0] + " of " + st.part[1] + " is done. Part " + (st.part[0] + 1) + " starts soon by itself; keep this page open."];
  const p = st && st.progress, lines = [];
  if (p) lines.push("Session " + p.session + " of " + Math.max(p.sessions, p.session) + " is done (labels " + p.labels + " of " + p.budget + ").");
  lines.push("The agent is training on your answers.");
  if (st && st.next_session_at) {
    const min = Math.max(1, Math.round((st.next_session_at - (Date.now() / 1000 + offset)) / 60));
    lines.push("The next session starts in about " + min + " minute" + (min === 1 ? "" : "s") + ".");
  }
  lines.push("New clips appear here by themselves; keep this page open.");
  return ["Thank you!", lines.join(" ")];
}
function waitScreen() {
  mode = "wait"; show("wait");
  const [title, text] = waitText();
  $("wait-title").textContent = title; $("wait-text").textContent = text;
  clearTimeout(pollTimer);
  pollTimer = setTimeout(async () => {
    const now = await refresh();
    if (now && now.phase === "done") return doneScreen();
    if (now && now.phase === "labelling" && now.queries.some(q => !q.answered)) begin(); else waitScreen();
  }, 1000);
}
// The last query of the study is answered: the final screen, for good (no more polling).
function doneScreen() {
  mode = "done"; show("done"); clearTimeout(pollTimer);
  if ([UNREACHABLE, UNPROVEN].includes($("status").textContent)) say("");
  const survey = st && st.survey;
  if (survey && !survey.submitted && !$("survey").children.length) buildSurvey(survey.questions);
}
function buildSurvey(questions) {
  const form = $("survey");
  for (const q of questions) {
    const set = document.createElement("fieldset"), legend = document.createElement("legend");
    legend.textContent = q.name.replace(/_/g, " ") + (q.multiple ? " (all that apply)" : "");
    set.appendChild(legend);
    for (const v of q.options) {
      const label = document.createElement("label"), input = document.createElement("input");
      input.type = q.multiple ? "checkbox" : "radio"; input.name = q.name; input.value = v;
      label.append(input, " " + v.replace(/_/g, " ")); set.append(label, document.createElement("br"));
    }
    form.appendChild(set);
  }
  const button = document.createElement("button"); button.type = "submit"; button.textContent = "Submit";
  form.appendChild(button);
  $("survey-intro").classList.remove("hidden"); form.classList.remove("hidden");
}
$("survey").addEventListener("submit", async ev => {
  ev.preventDefault();
  const data = {};
  for (const el of $("survey").querySelectorAll("input:checked")) {
    if (el.type === "checkbox") (data[el.name] = data[el.name] || []).push(el.value); else data[el.name] = el.value;
  }
  const r = await api("/api/participant", data);
  $("survey-status").textContent = r.status === 200 ? "Saved. Thank you! You may close this page." :
    r.status <= 0 ? "Not saved: " + (r.status === 0 ? "server unreachable" : "not the study's server") + "; try again." :
    "Not saved: " + (r.data.error || r.status);
  if (r.status === 200) $("survey").classList.add("hidden");
});
async function next() {
  idx += 1;
  if (idx < queue.length) return showItem();
  if (practice) {
    await api("/api/practice_done", {});
    say("Practice done. The real queries start now.");
    return begin();
  }
  waitScreen();  // every query of the session is answered: the done screen, polling
}
async function answer(choice) {
  if (busy) return;  // a second key press while the first is in flight
  if (!seen2) { say(WATCH2); return; }
  if (side() && !(played[0] && played[1])) { say(WATCHBOTH); return; }
  busy = true;
  const q = queue[idx];
  if (practice) return next();
  const r = await api("/api/answer", {query_id: q.id, choice: choice, time_taken_s: (performance.now() - shownAt) / 1000});
  if (r.status === 200 && r.data.done) { await refresh(); return doneScreen(); }
  if (r.status === 200 || r.status === 409) return next();  // 409: it was recorded already
  // Unreachable, not the study's server, or the session is gone (404): wait for the server
  // and ask it again what is unanswered (an answer that did not arrive is shown again).
  if (r.status <= 0 || r.status === 404) { busy = false; waitScreen(); if (r.status === -1) say(UNPROVEN); return; }
  say("Not recorded (" + r.status + "): " + (r.data.error || "") + ". Try again.");
  busy = false;
}
document.addEventListener("keydown", ev => {
  if (ev.repeat || ev.altKey || ev.ctrlKey || ev.metaKey) return;
  if (ev.target && ev.target.closest && ev.target.closest("form")) return;  // the survey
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
function boot() { refresh().then(now => {
  if (!now && mode === "start") setTimeout(boot, 1000);
  else if (now && now.phase === "done" && mode === "start") doneScreen();
}); }
boot();
</script></body></html>
"""

// fit2ear capture page: polls /api/status and /api/recordings, sends start/stop.
"use strict";
const token = document.body.dataset.token;
const $ = (id) => document.getElementById(id);

async function post(url, body) {
  const r = await fetch(url, {
    method: "POST",
    headers: { "Content-Type": "application/json", "X-Fit2ear-Token": token },
    body: JSON.stringify(body || {}),
  });
  let j = {};
  try { j = await r.json(); } catch (e) { j = { ok: false, error: "HTTP " + r.status }; }
  return j;
}

function say(text, bad) {
  const m = $("message");
  m.textContent = text;
  m.className = bad ? "bad" : "ok";
}

$("start").addEventListener("click", async () => {
  const j = await post("/api/start", {
    label: $("label").value.trim(), side: $("side").value, capture: $("capture").value, feature_card: $("card").checked,
  });
  say(j.ok ? "start sent to the phone" : j.error, !j.ok);
});

$("stop").addEventListener("click", async () => {
  const j = await post("/api/stop", {});
  say(j.ok ? "stop sent to " + j.phones + " phone(s)" : j.error, !j.ok);
});

let lastPreview = null;
async function refreshStatus() {
  try {
    const s = await (await fetch("/api/status")).json();
    $("phones").textContent = s.phones.length;
    $("refusals").textContent = s.refusals;
    const active = s.phones.find((p) => p.scan);
    if (active) {
      const sc = active.scan;
      $("scan").textContent = sc.folder;
      $("frames").textContent = sc.frames;
      $("imu").textContent = sc.imu_rate_hz.toFixed(1) + " Hz (" + sc.imu_rows + " rows)";
      $("drops").textContent = sc.drops;
      $("errors").textContent = sc.errors;
      $("robot").textContent = sc.robot;
      if (sc.preview_n !== null && sc.preview_n !== lastPreview) {
        lastPreview = sc.preview_n;
        $("preview").src = "/api/preview/" + encodeURIComponent(sc.folder) + "?n=" + sc.preview_n;
      }
    } else {
      $("scan").textContent = "-";
      $("robot").textContent = s.robot ? "arm at " + s.robot : "no arm configured";
    }
    const ev = $("events");
    ev.innerHTML = "";
    for (const e of s.events.slice().reverse().slice(0, 15)) {
      const li = document.createElement("li");
      li.textContent = e;
      ev.appendChild(li);
    }
    window.lastReconstructions = s.reconstructions || {};
  } catch (e) { /* server restarting */ }
}

function mb(bytes) { return (bytes / 1e6).toFixed(1) + " MB"; }

async function refreshRecordings() {
  try {
    const list = await (await fetch("/api/recordings")).json();
    const body = $("recordings").querySelector("tbody");
    body.innerHTML = "";
    const rec = window.lastReconstructions || {};
    for (const r of list) {
      const tr = document.createElement("tr");
      const cells = [r.name, r.frames, r.imu_rows, r.joint_lines,
        r.duration_s === null ? "-" : r.duration_s.toFixed(1) + " s", mb(r.bytes), r.incomplete ? "incomplete" : "complete"];
      for (const c of cells) {
        const td = document.createElement("td");
        td.textContent = c;
        tr.appendChild(td);
      }
      const td = document.createElement("td");
      const state = rec[r.name];
      if (r.has_report) {
        const a = document.createElement("a");
        a.href = "/data/" + encodeURIComponent(r.name) + "/reconstruction/report.html";
        a.textContent = "report";
        td.appendChild(a);
        td.appendChild(document.createTextNode(" "));
      }
      if (state === "running") {
        td.appendChild(document.createTextNode("running..."));
      } else {
        const b = document.createElement("button");
        b.textContent = "reconstruct";
        b.addEventListener("click", async () => {
          const j = await post("/api/reconstruct/" + encodeURIComponent(r.name), {});
          say(j.ok ? "reconstruct started for " + r.name : j.error, !j.ok);
        });
        td.appendChild(b);
        if (state) td.appendChild(document.createTextNode(" " + state));
      }
      tr.appendChild(td);
      body.appendChild(tr);
    }
  } catch (e) { /* ignore */ }
}

refreshStatus();
refreshRecordings();
setInterval(refreshStatus, 500);
setInterval(refreshRecordings, 3000);

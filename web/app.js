// Landing page: rover status, console link and the mission history (read-only GETs).
"use strict";

const API = "/api/v1";
const METRICS = ["distance_m", "rot_distance_m", "energy_kj_per_m", "failures", "recoveries",
                 "rmse_wheel_contact_m", "time_to_goal_s"];

function fmt(v) {
  if (v === null || v === undefined) return "";
  return Number.isInteger(v) ? String(v) : Number(v).toFixed(3);
}

function cell(tr, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  tr.appendChild(td);
  return td;
}

async function loadHealth() {
  const h = await (await fetch(`${API}/health`)).json();
  const link = document.getElementById("console-link");
  if (h.console_url) {
    link.href = h.console_url.replace("://0.0.0.0", `://${location.hostname}`);
  } else {
    link.removeAttribute("href");
    link.textContent = "3D operator console (not running)";
  }
  const busy = h.running_mission ? `driving mission ${h.running_mission}` : "idle";
  document.getElementById("health").textContent =
    `site ${h.site}; rover ${busy}; ${h.queued_missions} queued` +
    (h.auth_required ? "; changes need a token" : "");
}

async function loadMissions() {
  const rows = await (await fetch(`${API}/missions?limit=200`)).json();
  const body = document.querySelector("#missions tbody");
  body.replaceChildren();
  if (rows.length === 0) {
    const tr = document.createElement("tr");
    cell(tr, "no missions yet").colSpan = 12;
    body.appendChild(tr);
    return;
  }
  for (const m of rows) {
    const tr = document.createElement("tr");
    cell(tr, m.id);
    cell(tr, m.status, m.status);
    cell(tr, m.site_id);
    cell(tr, new Date(m.created_s * 1000).toISOString().replace("T", " ").slice(0, 19));
    for (const k of METRICS) cell(tr, fmt(m.metrics[k]));
    const td = cell(tr, "");
    if (m.report_url) {
      const a = document.createElement("a");
      a.href = m.report_url;
      a.textContent = "report";
      td.appendChild(a);
    }
    body.appendChild(tr);
  }
}

async function refresh() {
  try { await Promise.all([loadHealth(), loadMissions()]); }
  catch (err) { document.getElementById("health").textContent = `API unreachable: ${err}`; }
}

refresh();
setInterval(refresh, 5000);

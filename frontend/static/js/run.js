// Run page: server-binned series drawn at once, then live deltas over Server-Sent Events. A dropped
// connection (network offline, server restart) reconnects from the last event id, so nothing is missed.
(function () {
  "use strict";
  const $ = (id) => document.getElementById(id);
  const root = $("run");
  const runId = root.dataset.runId;
  let lastEventId = Number(root.dataset.after || 0);
  let run = JSON.parse($("run-data").textContent);
  const series = JSON.parse($("series-data").textContent);
  const stage = { index: null, done: 0, secondsPerEpisode: null };
  const TERMINAL = ["done", "failed", "stopped"];
  const IDS = {
    outcomes: "chart-outcomes", ret: "chart-return", components: "chart-components",
    curriculum: "chart-curriculum", eps: "chart-eps",
  };

  function drawNow() {
    if (series.bin.length) { $("charts").hidden = false; $("episodes-empty").hidden = true; }
    window.LFCharts.draw(series, IDS);
    $("episode-count").textContent = String(series.episodes);
    $("last-episode").textContent = series.last_index >= 0 ? String(series.last_index) : "—";
    $("series-note").textContent = series.width > 1
      ? `${series.episodes} episodes shown as ${series.bin.length} bins of ${series.width} (aggregated on the server).` : "";
  }

  let drawPending = false;
  function scheduleDraw() { // live episodes arrive in bursts: one redraw per 150 ms at most
    if (drawPending) return;
    drawPending = true;
    setTimeout(() => { drawPending = false; drawNow(); }, 150);
  }

  function fmtDuration(s) {
    if (!Number.isFinite(s) || s < 0) return "—";
    if (s < 90) return `${Math.round(s)} s`;
    if (s < 5400) return `${Math.round(s / 60)} min`;
    return `${(s / 3600).toFixed(1)} h`;
  }

  function drawProgress() {
    const liveDone = Math.max(run.episodes_done, series.episodes);
    const inStage = run.state === "training" ? Math.max(0, liveDone - run.episodes_done) : 0;
    const stageLen = run.current_stage_episodes;  // from the run's schedule (rl/schedule.py)
    // Stages are numbered from 0 everywhere (pages, proposals, reports, CLI, API stage_index).
    const ended = TERMINAL.includes(run.state);
    $("stage-row").hidden = ended; // a finished run has no current stage
    $("stage-label").textContent = `${Math.min(run.stages_done, run.total_stages - 1)} (of 0–${run.total_stages - 1})`;
    $("stage-progress").max = stageLen;
    $("stage-progress").value = inStage;
    $("stage-text").textContent = run.state === "training" ? `${inStage} / ${stageLen} episodes` : run.state.replace("_", " ");
    $("budget-progress").max = run.total_episodes;
    $("budget-progress").value = liveDone;
    $("budget-text").textContent = `${liveDone} / ${run.total_episodes} episodes · ${run.stages_done} of ` +
      `${run.total_stages} stages done` + (ended ? ` · ${run.state}` : "");
    const spe = stage.secondsPerEpisode;
    $("eta").textContent = spe && !TERMINAL.includes(run.state)
      ? `ETA: stage ${fmtDuration((stageLen - inStage) * spe)}, budget ${fmtDuration((run.total_episodes - liveDone) * spe)} of training (reviews not counted)`
      : "";
  }

  function drawControls() {
    const ended = TERMINAL.includes(run.state);
    $("pause").disabled = ended || run.state === "paused" || run.control === "pause";
    $("resume").disabled = ended || !(run.state === "paused" || run.control === "pause");
    $("stop").disabled = ended || run.control === "stop";
    $("approval-mode").disabled = ended;
    $("approval-mode").value = run.approval_mode;
    const pending = $("run-control");
    pending.hidden = !run.control;
    pending.textContent = run.control ? `${run.control} requested: acts at the next stage boundary` : "";
  }

  function syncReplayStages() { // the replay form offers every trained stage, newest first
    const select = $("replay-stage");
    if (!select || select.options.length === run.stages_done) return;
    select.textContent = "";
    for (let i = run.stages_done - 1; i >= 0; i--) select.add(new Option(String(i), String(i)));
    $("replay-record").disabled = run.stages_done === 0;
    const empty = $("replay-empty");
    if (empty) empty.hidden = run.stages_done > 0;
  }

  function setState(payload) {
    Object.assign(run, payload);
    syncReplayStages();
    const el = $("run-state");
    el.textContent = run.state.replace("_", " ");
    el.className = `state state-${run.state}`;
    $("run-error").textContent = run.error || "";
    $("run-error").hidden = !run.error;
    drawControls();
    drawProgress();
  }

  // The panel as the server last rendered it: the live one differs (the diff view, a draft comment or edit),
  // so a refresh replaces it only when the server's rendering changed, never a reviewer's unsent work for nothing.
  let panelHtml = $("proposal-panel").innerHTML;

  async function refreshProposal() {
    const res = await fetch(`/runs/${runId}/proposal-panel`).catch(() => null); // offline: the next event retries
    if (!res || !res.ok) return;
    const holder = document.createElement("div");
    holder.innerHTML = await res.text();
    const fresh = holder.querySelector("#proposal-panel");
    const old = $("proposal-panel");
    const focused = old.contains(document.activeElement) ? document.activeElement.id : null;
    if (fresh.innerHTML === panelHtml) return;
    panelHtml = fresh.innerHTML;
    old.replaceWith(fresh);
    window.LFProposal.init({ onDecided: refreshProposal });
    if (focused && $(focused)) $(focused).focus();
  }

  async function refreshAudit() { // audit trail, proposal list and agent call log, from the server-rendered page
    const res = await fetch(`/runs/${runId}`).catch(() => null); // offline: the next event retries
    if (!res || !res.ok) return;
    const doc = new DOMParser().parseFromString(await res.text(), "text/html");
    for (const id of ["audit-box", "proposals-box", "calls-box", "evaluation-box", "preferences-box"]) {
      const fresh = doc.getElementById(id);
      const old = $(id);
      if (!fresh || !old) continue;
      // What the reader has opened (a call's prompt, an edit diff) stays open: compare with it carried over,
      // then move the live node itself into the fresh box, so a fetch still in flight fills what is shown.
      const opened = [...old.querySelectorAll("details[open][data-keep]")];
      const twin = (box) => fresh.querySelector(`details[data-keep="${CSS.escape(box.dataset.keep)}"]`);
      for (const box of opened) twin(box)?.replaceWith(box.cloneNode(true));
      if (fresh.innerHTML === old.innerHTML) continue;
      for (const box of opened) twin(box)?.replaceWith(box);
      old.replaceWith(fresh);
    }
  }

  $("annotate-form").addEventListener("submit", async (ev) => { // tags, notes, archived: PATCH /api/runs/N
    ev.preventDefault();
    const tags = $("annotate-tags").value.split(",").map((t) => t.trim()).filter(Boolean);
    const body = { tags, notes: $("annotate-notes").value, archived: $("annotate-archived").checked };
    const res = await window.LFApi.json("PATCH", `/api/runs/${runId}`, body, "nothing was saved");
    $("annotate-status").textContent = res.ok ? "saved" : window.LFApi.describe(res);
  });

  // The replay panel refreshes the preference list after a choice (an ended run has no event stream).
  window.LFRunPage = Object.freeze({ refresh: refreshAudit });

  async function control(path, method, body) {
    $("control-error").textContent = "";
    const res = await fetch(path, { method, headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) })
      .catch(() => null);
    if (!res) { $("control-error").textContent = "the server is not reachable: try again when back online"; return; }
    const data = await res.json().catch(() => ({}));
    if (!res.ok) { $("control-error").textContent = typeof data.detail === "string" ? data.detail : `failed (${res.status})`; return; }
    setState(data);
  }

  let stopArmed = null;
  $("pause").addEventListener("click", () => control(`/api/runs/${runId}/control`, "POST", { action: "pause" }));
  $("resume").addEventListener("click", () => control(`/api/runs/${runId}/control`, "POST", { action: "resume" }));
  $("stop").addEventListener("click", () => {
    const btn = $("stop");
    if (!stopArmed) { // two steps, no modal dialog: the first click arms, the second stops
      btn.textContent = "Confirm stop";
      stopArmed = setTimeout(() => { stopArmed = null; btn.textContent = "Stop"; }, 5000);
      return;
    }
    clearTimeout(stopArmed); stopArmed = null; btn.textContent = "Stop";
    control(`/api/runs/${runId}/control`, "POST", { action: "stop" });
  });
  $("approval-mode").addEventListener("change", (ev) =>
    control(`/api/runs/${runId}/approval-mode`, "PUT", { approval_mode: ev.target.value }));

  document.addEventListener("toggle", async (ev) => {
    const box = ev.target;
    if (!box.classList || !box.classList.contains("call") || !box.open || box.dataset.loaded) return;
    const res = await fetch(`/api/agent-calls/${box.dataset.callId}`).catch(() => null);
    if (!res || !res.ok) return; // offline or gone: opening the call again retries
    const data = await res.json();
    const body = box.querySelector(".call-text");
    body.textContent = "";
    for (const [label, text] of [["Prompt", data.prompt], ["Response", data.response]]) {
      const h = document.createElement("h4"); h.textContent = label;
      const pre = document.createElement("pre"); pre.textContent = text || "(empty)";
      body.append(h, pre);
    }
    box.dataset.loaded = "1";
  }, true);

  // --- live events -------------------------------------------------------------------------
  function applyEpisodes(payload) {
    for (const e of payload.episodes) {
      if (!window.LFCharts.addEpisode(series, e, payload.stage_index ?? 0, payload.eps ?? 0)) continue;
      if (stage.index !== payload.stage_index) { stage.index = payload.stage_index; }
      if (e.wall_time > 0 && e.index >= run.episodes_done) {
        stage.secondsPerEpisode = e.wall_time / (e.index - run.episodes_done + 1);
      }
    }
  }

  // A stage rerun after its worker was lost drops the episodes its lost attempt streamed: reload the
  // curves from the server; episodes streamed meanwhile are held back, then merged (repeats skipped).
  let held = null;
  async function rewind() {
    if (held) return;
    held = [];
    try {
      const res = await fetch(`/api/runs/${runId}/series`);
      if (res.ok) {
        const fresh = await res.json();
        for (const key of Object.keys(series)) delete series[key];
        Object.assign(series, fresh);
      }
    } catch (_) { /* offline: the page keeps its curves; the next reload shows the stored ones */ }
    const pending = held;
    held = null;
    for (const payload of pending) applyEpisodes(payload);
    scheduleDraw(); drawProgress();
  }

  let source = null;
  const live = (text, cls) => { $("live-status").textContent = text; $("live-status").className = `live ${cls || ""}`; };
  const stamp = () => { $("last-update").textContent = new Date().toLocaleTimeString(); };
  const track = (ev) => { if (ev.lastEventId) lastEventId = Math.max(lastEventId, Number(ev.lastEventId)); };

  function connect() {
    if (source) source.close();
    source = new EventSource(`/api/runs/${runId}/events?after=${lastEventId}`);
    source.onopen = () => live("live", "on");
    source.onerror = () => live(navigator.onLine ? "reconnecting…" : "offline", "off");
    source.addEventListener("episodes", (ev) => {
      track(ev);
      const payload = JSON.parse(ev.data);
      if (held) held.push(payload); else applyEpisodes(payload);
      scheduleDraw(); drawProgress(); stamp();
    });
    source.addEventListener("rewind", (ev) => { track(ev); rewind(); stamp(); });
    source.addEventListener("state", (ev) => { track(ev); setState(JSON.parse(ev.data)); stamp(); });
    source.addEventListener("proposal", (ev) => { track(ev); refreshProposal(); refreshAudit(); stamp(); });
    source.addEventListener("decision", (ev) => { track(ev); refreshProposal(); refreshAudit(); stamp(); });
    source.addEventListener("control", (ev) => { track(ev); refreshAudit(); refreshProposal(); stamp(); });
    source.addEventListener("preference", (ev) => { track(ev); refreshAudit(); stamp(); });
    source.addEventListener("evaluation", (ev) => {
      track(ev); refreshAudit(); $("evaluate-status").textContent = "evaluation stored"; stamp();
    });
    source.addEventListener("end", () => { source.close(); source = null; live("run ended", ""); refreshProposal(); });
  }

  window.addEventListener("offline", () => { if (source) { source.close(); source = null; } live("offline", "off"); });
  window.addEventListener("online", () => { if (!TERMINAL.includes(run.state) || !source) connect(); });

  $("evaluate-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    $("evaluate-error").textContent = "";
    const res = await fetch(`/api/runs/${runId}/evaluations`, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ episodes_per_cell: Number($("evaluate-episodes").value) }),
    }).catch(() => null);
    if (!res) { $("evaluate-error").textContent = "the server is not reachable: try again when back online"; return; }
    const data = await res.json().catch(() => ({}));
    if (!res.ok) {
      const detail = Array.isArray(data.detail) ? data.detail.map((d) => d.msg).join("; ") : data.detail;
      $("evaluate-error").textContent = detail || `failed (${res.status})`;
      return;
    }
    $("evaluate-status").textContent = `evaluating ${data.cells} cells on the workers…`;
    connect(); // (re)open from the last event: a finished run's stream may be ending right now
  });

  window.LFProposal.init({ onDecided: refreshProposal });
  const smoothing = $("smoothing");
  const chosen = Number(localStorage.getItem("lf-smoothing")) || 20;
  if ([...smoothing.options].some((o) => Number(o.value) === chosen)) smoothing.value = String(chosen);
  window.LFCharts.setWindow(Number(smoothing.value));
  smoothing.addEventListener("change", () => {
    localStorage.setItem("lf-smoothing", smoothing.value);
    window.LFCharts.setWindow(Number(smoothing.value));
    drawNow();
  });
  window.LFCharts.bindAxis($("x-axis"), drawNow);
  setState({});
  drawNow(); // the stored series at once, without the live debounce
  connect();
})();

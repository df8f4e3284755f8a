// The experiment page: one event stream for all its runs (progress rows), the results panel swapped in
// again when an evaluation lands (and now and then while runs train, for the curves), and the controls.
(function () {
  "use strict";
  const root = document.getElementById("experiment");
  if (!root) return;
  const id = root.dataset.experimentId;
  const streamState = document.getElementById("stream-state");
  const CURVES_REFRESH_MS = 20000; // the curves move with training; the tables only with evaluations
  let refreshTimer = null;
  let lastRefresh = Date.now();

  function drawCurves() {
    const data = document.getElementById("experiment-curves-data");
    const curves = data ? JSON.parse(data.textContent) : [];
    const ok = curves.length ? LFCharts.bands(curves, "experiment-curves") : false;
    document.body.dataset.chartsRendered = ok ? "true" : "empty";
  }

  async function refreshResults() {
    refreshTimer = null;
    lastRefresh = Date.now();
    const res = await fetch(`/experiments/${id}/results`).catch(() => null);
    if (!res || !res.ok) return; // the next event tries again
    document.getElementById("results-slot").innerHTML = await res.text();
    drawCurves();
    document.body.dataset.resultsRefreshed = String(Number(document.body.dataset.resultsRefreshed || 0) + 1);
  }

  function soon(ms) {
    if (!refreshTimer) refreshTimer = setTimeout(refreshResults, ms);
  }

  function updateRow(run) {
    const row = document.querySelector(`#experiment-runs tr[data-run-id="${run.id}"]`);
    if (!row) return false;
    const state = row.querySelector("[data-field=state]");
    state.textContent = run.state.replace("_", " ");
    state.className = `state state-${run.state}`;
    row.querySelector("[data-field=error]").textContent = run.error.slice(0, 200);
    row.querySelector("progress").value = run.episodes_done;
    row.querySelector("[data-field=episodes]").textContent = `${run.episodes_done} / ${run.total_episodes}`;
    const evaluated = row.querySelector("[data-field=evaluated]");
    const was = evaluated.textContent === "yes";
    evaluated.textContent = run.evaluated ? "yes" : "—";
    return run.evaluated && !was;
  }

  function counts() {
    const rows = [...document.querySelectorAll("#experiment-runs tbody tr")];
    const finished = rows.filter((r) => /^(done|failed|stopped)$/.test(r.querySelector("[data-field=state]").textContent)).length;
    const evaluated = rows.filter((r) => r.querySelector("[data-field=evaluated]").textContent === "yes").length;
    document.getElementById("experiment-counts").textContent = `${finished} / ${rows.length} runs finished, ${evaluated} evaluated`;
  }

  function connect() {
    const source = new EventSource(`/api/experiments/${id}/events?after=${root.dataset.after}`);
    source.onopen = () => { streamState.textContent = "live"; };
    source.addEventListener("runs", (event) => {
      root.dataset.after = event.lastEventId || root.dataset.after;
      const data = JSON.parse(event.data);
      document.getElementById("experiment-status").textContent = data.status;
      const newlyEvaluated = data.runs.map(updateRow).some(Boolean);
      counts();
      if (newlyEvaluated) soon(1000);
      else if (Date.now() - lastRefresh > CURVES_REFRESH_MS) soon(0);
    });
    source.addEventListener("end", (event) => {
      document.getElementById("experiment-status").textContent = JSON.parse(event.data).status;
      streamState.textContent = "finished";
      source.close();
      soon(0);
    });
    source.onerror = () => { if (source.readyState !== EventSource.CLOSED) streamState.textContent = "reconnecting"; };
  }

  const controls = document.getElementById("experiment-controls");
  if (controls) {
    controls.addEventListener("click", async (event) => {
      const button = event.target.closest("button[data-action]");
      if (!button) return;
      const message = document.getElementById("control-message");
      button.disabled = true;
      const res = await LFApi.json("POST", `/api/experiments/${id}/control`, { action: button.dataset.action }, "try again");
      button.disabled = false;
      if (!res.ok) { message.textContent = LFApi.describe(res); return; }
      const skipped = res.data.skipped.length ? `, ${res.data.skipped.length} skipped (${res.data.skipped[0].reason})` : "";
      message.textContent = `${button.dataset.action}: ${res.data.applied.length} runs${skipped}`;
    });
  }

  drawCurves();
  connect();
})();

// Run page: live charts from Server-Sent Events (deltas only), review actions, proposal refresh.
(function () {
  "use strict";
  const root = document.getElementById("run");
  const runId = root.dataset.runId;
  const WINDOW = 20; // episodes in the rolling S/C/TO window
  const episodes = [];
  const seen = new Set();

  function rolling(outcome) {
    const out = [];
    let count = 0;
    for (let i = 0; i < episodes.length; i++) {
      if (episodes[i].outcome === outcome) count++;
      if (i >= WINDOW && episodes[i - WINDOW].outcome === outcome) count--;
      out.push((100 * count) / Math.min(i + 1, WINDOW));
    }
    return out;
  }

  const layout = (title, ytitle) => ({
    title: { text: title }, uirevision: "keep", margin: { t: 40, r: 10, l: 50, b: 40 },
    xaxis: { title: { text: "episode" } }, yaxis: { title: { text: ytitle } }, legend: { orientation: "h" },
  });

  function draw() {
    if (!window.Plotly || episodes.length === 0) return;
    document.getElementById("episodes-empty").hidden = true;
    const x = episodes.map((e) => e.index);
    Plotly.react("chart-outcomes", [
      { x, y: rolling("success"), name: "success %", line: { color: "#2e7d32" } },
      { x, y: rolling("collision"), name: "collision %", line: { color: "#c62828" } },
      { x, y: rolling("timeout"), name: "timeout %", line: { color: "#ef6c00" } },
    ], layout(`Outcomes (rolling ${WINDOW})`, "%"), { responsive: true });
    Plotly.react("chart-return", [
      { x, y: episodes.map((e) => e.ret), name: "return", mode: "lines+markers", marker: { size: 4 } },
    ], layout("Episode return", "return"), { responsive: true });
    const names = [...new Set(episodes.flatMap((e) => Object.keys(e.components)))].sort();
    Plotly.react("chart-components", names.map((n) => ({
      x, y: episodes.map((e) => e.components[n] ?? 0), name: n, mode: "lines",
    })), layout("Reward components (sum per episode)", "value"), { responsive: true });
    document.getElementById("episode-count").textContent = String(episodes.length);
  }

  function setState(payload) {
    const el = document.getElementById("run-state");
    el.textContent = payload.state.replace("_", " ");
    el.className = `state state-${payload.state}`;
    const err = document.getElementById("run-error");
    err.textContent = payload.error || "";
    err.hidden = !payload.error;
    const bar = document.getElementById("budget-progress");
    bar.max = payload.total_episodes;
    bar.value = payload.episodes_done;
    document.getElementById("budget-text").textContent =
      `${payload.episodes_done} / ${payload.total_episodes} episodes · stage ${payload.stages_done} / ${payload.total_stages}`;
  }

  async function refreshProposal() {
    const html = await (await fetch(`/runs/${runId}`)).text();
    const doc = new DOMParser().parseFromString(html, "text/html");
    const fresh = doc.getElementById("proposal-panel");
    if (fresh) document.getElementById("proposal-panel").replaceWith(fresh);
    initProposal();
  }

  async function act(path, body) {
    const errEl = document.getElementById("action-error");
    errEl.textContent = "";
    const res = await fetch(path, {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
    });
    if (!res.ok) {
      const data = await res.json().catch(() => ({}));
      const detail = Array.isArray(data.detail) ? data.detail.map((d) => `${d.loc.slice(-1)[0]}: ${d.msg}`).join("; ") : data.detail;
      errEl.textContent = detail || `request failed (${res.status})`;
      return;
    }
    await refreshProposal();
  }

  function initProposal() {
    const panel = document.getElementById("proposal");
    const dataEl = document.getElementById("proposal-data");
    if (dataEl && window.LFReview) {
      const data = JSON.parse(dataEl.textContent);
      window.LFReview.mergeView(document.getElementById("reward-diff"), {
        original: data.base, modified: data.code, labels: { original: "active", modified: "proposed" },
      });
    }
    const id = panel.dataset.proposalId;
    const approve = document.getElementById("approve");
    if (approve) approve.addEventListener("click", () => act(`/api/proposals/${id}/approve`, {}));
    const reject = document.getElementById("reject");
    if (reject) reject.addEventListener("click", () =>
      act(`/api/proposals/${id}/reject`, { comment: document.getElementById("reject-comment").value }));
  }

  function connect() {
    const source = new EventSource(`/api/runs/${runId}/events`);
    const stamp = () => { document.getElementById("last-update").textContent = new Date().toLocaleTimeString(); };
    source.addEventListener("episodes", (ev) => {
      for (const e of JSON.parse(ev.data).episodes) {
        if (!seen.has(e.index)) { seen.add(e.index); episodes.push(e); }
      }
      episodes.sort((a, b) => a.index - b.index);
      draw(); stamp();
    });
    source.addEventListener("state", (ev) => { setState(JSON.parse(ev.data)); stamp(); });
    source.addEventListener("proposal", () => { refreshProposal(); stamp(); });
    source.addEventListener("end", () => source.close());
  }

  initProposal();
  connect();
})();

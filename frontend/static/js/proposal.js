// Proposal review panel: side-by-side / unified reward diff, Approve, Edit and approve (editor,
// re-validated and dry-run on save, errors marked on their line), Reject with a comment and/or feedback;
// the steering controls (curriculum grid, eps, structured feedback) go with each decision; a failed round
// offers Re-plan (with a team), Write the reward by hand, Continue with the active reward.
// Keyboard: a / e / r outside text fields; Escape closes the edit or reject panel (window.LFProposal).
(function () {
  "use strict";
  let current = null; // {id, diff, editor, onDecided}

  const $ = (id) => document.getElementById(id);

  const post = (path, body) =>
    window.LFApi.json("POST", path, body, "nothing was decided; try again when back online");
  const describe = window.LFApi.describe;

  function showError(text) {
    const el = $("action-error");
    if (el) el.textContent = text || "";
  }

  function renderDiff(mode) {
    const el = $("reward-diff");
    const dataEl = $("proposal-data");
    if (!el || !dataEl || !window.LFReview) return;
    if (current.diff) current.diff.destroy();
    el.textContent = "";
    const data = JSON.parse(dataEl.textContent);
    current.diff = mode === "unified"
      ? window.LFReview.unifiedView(el, { original: data.base, modified: data.code, label: "Reward diff, unified" })
      : window.LFReview.mergeView(el, {
        original: data.base, modified: data.code, labels: { original: "active reward", modified: "proposed reward" },
      });
    const toggle = $("toggle-diff");
    toggle.textContent = mode === "unified" ? "Side-by-side view" : "Unified view";
    toggle.setAttribute("aria-pressed", String(mode === "unified"));
    $("diff-title").textContent = mode === "unified"
      ? "Reward code: changes from the active reward, inline"
      : "Reward code: active (left) vs proposed (right)";
    current.mode = mode;
  }

  async function decided(result) {
    if (!result.ok) { showError(describe(result)); return false; }
    if (current.onDecided) await current.onDecided();
    return true;
  }

  /** The steering part of a decision: another cell, this stage's eps, structured feedback (only what was set). */
  function steering() {
    const body = {};
    const panel = $("proposal");
    const chosen = document.querySelector('#cell-grid input[name="cell"]:checked');
    if (chosen && chosen.value !== panel.dataset.cell) body.curriculum_cell = chosen.value;
    const eps = $("stage-eps");
    if (eps && eps.value !== "" && Number(eps.value) !== Number(eps.dataset.default)) body.eps = Number(eps.value);
    const feedback = {};
    const next = $("fb-next-cell");
    if (next && next.value) feedback.next_cell = next.value;
    const components = {};
    for (const sel of document.querySelectorAll("#feedback-form select[data-component]")) {
      if (sel.value) components[sel.dataset.component] = sel.value;
    }
    if (Object.keys(components).length) feedback.components = components;
    if (Object.keys(feedback).length) body.feedback = feedback;
    return body;
  }

  /** A failed round needs a cell: the agents' pick or one chosen in the grid. */
  function needsCell() {
    if ($("proposal").dataset.cell || document.querySelector('#cell-grid input[name="cell"]:checked')) return false;
    showError("This round chose no curriculum cell: pick one in the grid first.");
    return true;
  }

  function openEditor() {
    const panel = $("edit-panel");
    if ($("reject-panel")) $("reject-panel").hidden = true;
    panel.hidden = false;
    if (!current.editor) {
      const data = JSON.parse($("proposal-data").textContent);
      const doc = data.code || data.base; // a failed round has no reward: start from the active one
      current.editor = window.LFReview.editor($("editor"), { doc, label: "Reward code editor (Python)" });
    }
    current.editor.focus();
  }

  function showCheck(check) {
    const out = $("edit-result");
    window.LFReview.clearErrors(current.editor);
    out.textContent = "";
    const list = document.createElement("ul");
    for (const err of check.errors || []) {
      if (err.line) window.LFReview.markError(current.editor, err.line, err.message);
      const li = document.createElement("li"); li.className = "error";
      li.textContent = err.line ? `Line ${err.line}: ${err.message}` : err.message; list.appendChild(li);
    }
    for (const w of check.warnings || []) {
      const li = document.createElement("li"); li.className = "warning"; li.textContent = `warning: ${w}`; list.appendChild(li);
    }
    const head = document.createElement("p");
    head.className = check.ok ? "ok" : "error";
    head.textContent = check.ok ? "Checks and dry run passed." : "The code is rejected; fix the marked line(s). Approval is blocked.";
    out.append(head, list);
  }

  async function validate() {
    $("edit-result").textContent = "checking…";
    const res = await post(`/api/proposals/${current.id}/validate`, { reward_code: current.editor.getValue() });
    if (!res.ok) { $("edit-result").textContent = describe(res); return null; }
    showCheck(res.data);
    return res.data;
  }

  async function approveEdited() {
    if (needsCell()) return;
    const button = $("approve-edited");
    button.disabled = true;
    $("edit-result").textContent = "checking and approving…";
    try {
      const res = await post(`/api/proposals/${current.id}/approve`, {
        ...steering(), reward_code: current.editor.getValue(), comment: $("edit-comment").value,
      });
      if (res.status === 422 && res.data && res.data.errors) { showCheck({ ok: false, errors: res.data.errors }); return; }
      if (!res.ok) { $("edit-result").textContent = describe(res); return; }
      await decided(res);
    } finally {
      button.disabled = false;
    }
  }

  function openReject() {
    $("edit-panel").hidden = true;
    $("reject-panel").hidden = false;
    $("reject-comment").focus();
  }

  async function sendReject() {
    const comment = $("reject-comment").value;
    const { feedback } = steering();
    if (!comment.trim() && !feedback) {
      showError("A rejection needs a comment or feedback (next cell, components) telling the agents what to change.");
      $("reject-comment").focus();
      return;
    }
    await decided(await post(`/api/proposals/${current.id}/reject`, feedback ? { comment, feedback } : { comment }));
  }

  function initFailedRound() {
    $("replan").addEventListener("click", async () => {
      const team = $("replan-team").value;
      decided(await post(`/api/proposals/${current.id}/replan`, { agent_team: team }));
    });
    $("keep-reward").addEventListener("click", async () => {
      if (needsCell()) return;
      decided(await post(`/api/proposals/${current.id}/approve`, { ...steering(), keep_active_reward: true }));
    });
    $("edit").addEventListener("click", openEditor);
    $("validate").addEventListener("click", validate);
    $("approve-edited").addEventListener("click", approveEdited);
    $("cancel-edit").addEventListener("click", () => { $("edit-panel").hidden = true; $("edit").focus(); });
  }

  function onKey(ev) {
    if (!current || $("proposal")?.dataset.actionable !== "true") return;
    const t = ev.target;
    if (ev.key === "Escape") {
      if (!$("reject-panel").hidden) { $("reject-panel").hidden = true; $("reject").focus(); }
      return;
    }
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    if (t.closest && t.closest("input, textarea, select, [contenteditable=true], .cm-editor")) return;
    const action = { a: "approve", e: "edit", r: "reject" }[ev.key];
    if (action && $(action)) { ev.preventDefault(); $(action).click(); }
  }

  function init(opts) {
    const panel = $("proposal");
    if (!panel) return;
    current = { id: panel.dataset.proposalId, diff: null, editor: null, onDecided: (opts || {}).onDecided };
    if (!current.id) return;
    renderDiff(localStorage.getItem("lf-diff-mode") === "unified" ? "unified" : "split");
    $("toggle-diff").addEventListener("click", () => {
      const mode = current.mode === "unified" ? "split" : "unified";
      localStorage.setItem("lf-diff-mode", mode);
      renderDiff(mode);
    });
    if (panel.dataset.recoverable === "true") { initFailedRound(); return; }
    if (panel.dataset.actionable !== "true") return;
    $("approve").addEventListener("click", async () => decided(await post(`/api/proposals/${current.id}/approve`, {
      ...steering(), comment: $("approve-comment").value,
    })));
    $("edit").addEventListener("click", openEditor);
    $("validate").addEventListener("click", validate);
    $("approve-edited").addEventListener("click", approveEdited);
    $("cancel-edit").addEventListener("click", () => { $("edit-panel").hidden = true; $("edit").focus(); });
    $("reject").addEventListener("click", openReject);
    $("reject-send").addEventListener("click", sendReject);
    $("cancel-reject").addEventListener("click", () => { $("reject-panel").hidden = true; $("reject").focus(); });
  }

  document.addEventListener("keydown", onKey);
  // editor(): the open editor's handle (LFReview.editor API), or null before "Edit" was pressed.
  window.LFProposal = Object.freeze({ init, editor: () => (current && current.editor) || null });
  // The standalone proposal page reloads itself after a decision; the run page calls init itself.
  document.addEventListener("DOMContentLoaded", () => {
    if (!document.getElementById("series-data")) init({ onDecided: () => window.location.reload() });
  });
})();

// Runs list: delete an ended run in two clicks (the first arms the button for 5 s, no modal dialog); the row
// goes once the server has removed the run, its checkpoints and replays.
(function () {
  "use strict";
  const table = document.getElementById("runs-table");
  if (!table) return;
  table.addEventListener("click", async (ev) => {
    const button = ev.target.closest("button.run-delete");
    if (!button) return;
    if (!button.dataset.armed) {
      button.dataset.armed = "1";
      button.textContent = "Confirm delete";
      setTimeout(() => { delete button.dataset.armed; button.textContent = "Delete"; }, 5000);
      return;
    }
    button.disabled = true;
    const res = await window.LFApi.json("DELETE", `/api/runs/${button.dataset.runId}`, null, "nothing was deleted");
    if (res.ok) { button.closest("tr").remove(); return; }
    document.getElementById("runs-error").textContent = window.LFApi.describe(res);
    button.disabled = false;
  });
})();

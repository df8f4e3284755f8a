// Compare page: overlay the rolling success / collision rates and the return of the chosen runs.
(function () {
  "use strict";
  const dataEl = document.getElementById("compare-data");
  if (!dataEl || !window.Plotly) return;
  const series = JSON.parse(dataEl.textContent);
  const runs = JSON.parse(document.getElementById("compare-runs").textContent);
  const C = window.LFCharts;
  const draw = () => C.overlay(runs.map((r) => ({ name: `#${r.id} ${r.name}`, series: series[r.id] })),
    { success: "compare-success", collision: "compare-collision", ret: "compare-return" });
  C.bindAxis(document.getElementById("x-axis"), draw);
  draw();
  for (const r of runs) {
    const row = document.querySelector(`#compare-table tr[data-run-id="${r.id}"]`);
    const rates = C.recentRates(series[r.id], 100);
    const fmt = (v) => (v === null ? "—" : v.toFixed(0));
    row.querySelector(".s").textContent = fmt(rates.success);
    row.querySelector(".c").textContent = fmt(rates.collision);
    row.querySelector(".to").textContent = fmt(rates.timeout);
    row.querySelector(".n").textContent = `${rates.count} ep.`;
  }
  document.body.dataset.compareRendered = "true";
})();

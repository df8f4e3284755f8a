// Compare page: overlay the rolling success / collision rates and the return of the chosen runs.
(function () {
  "use strict";
  const dataEl = document.getElementById("compare-data");
  if (!dataEl || !window.Plotly) return;
  const series = JSON.parse(dataEl.textContent);
  const runs = JSON.parse(document.getElementById("compare-runs").textContent);
  const C = window.LFCharts;
  const layout = (title, y) => ({
    title: { text: title, font: { size: 14 } }, uirevision: "keep", height: 320, margin: { t: 36, r: 10, l: 50, b: 40 },
    xaxis: { title: { text: "episode" } }, yaxis: { title: { text: y } }, legend: { orientation: "h", y: -0.25 },
  });
  const label = (r) => `#${r.id} ${r.name}`;
  const traces = (fn) => runs.map((r) => ({ x: C.xs(series[r.id]), y: fn(series[r.id]), name: label(r), mode: "lines" }));
  const config = { responsive: true, displaylogo: false };
  Plotly.react("compare-success", traces((s) => C.rolling(s, "success")), layout(`Success %, rolling ${C.WINDOW}`, "%"), config);
  Plotly.react("compare-collision", traces((s) => C.rolling(s, "collision")), layout(`Collision %, rolling ${C.WINDOW}`, "%"), config);
  Plotly.react("compare-return", traces((s) => s.ret), layout("Episode return", "return"), config);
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

// Run charts (plotly) over server-binned series; live episodes merge into the last bin exactly as
// the server bins them (episode i is in bin floor(i / width)), so a long run stays ~1,500 points.
// Used by the run page, the compare page and the exported HTML reports (window.LFCharts).
(function () {
  "use strict";
  let WINDOW = 20; // episodes in the rolling S/C/TO window (the run page's smoothing select sets it)
  let AXIS = "episode"; // x axis of the training charts: episode, timestep or wall (training time)
  const AXES = { episode: "episode", timestep: "env timesteps", wall: "training time (s)" };
  const OUTCOMES = ["success", "collision", "timeout"];
  const COLORS = { success: "#2e7d32", collision: "#c62828", timeout: "#ef6c00" };

  function emptySeries() {
    return {
      width: 1, episodes: 0, last_index: -1, bin: [], count: [], success: [], collision: [], timeout: [],
      ret: [], stage: [], eps: [], components: {}, timeline: { bin: [], cell: [], eps_pick: [], count: [] },
      marks: [], timestep: [], wall: [], stage_offsets: {},
    };
  }

  /** Add one streamed episode; false if it was already counted (a replayed event). */
  function addEpisode(s, e, stage, eps) {
    if (e.index <= s.last_index) return false;
    const b = Math.floor(e.index / s.width);
    let i = s.bin.length - 1;
    // A stage seen for the first time starts where the training time so far ends (as the server lays them).
    if (s.stage_offsets[stage] === undefined) s.stage_offsets[stage] = s.wall.length ? Math.max(...s.wall) : 0;
    if (i < 0 || s.bin[i] !== b) {
      s.bin.push(b); s.count.push(0); s.ret.push(0); s.stage.push(stage); s.eps.push(eps);
      s.timestep.push(0); s.wall.push(0);
      for (const o of OUTCOMES) s[o].push(0);
      for (const name of Object.keys(s.components)) s.components[name].push(null);
      i += 1;
    }
    const n = s.count[i];
    s.ret[i] = (s.ret[i] * n + e.ret) / (n + 1);
    if (OUTCOMES.includes(e.outcome)) s[e.outcome][i] += 1;
    for (const [name, value] of Object.entries(e.components || {})) {
      if (!s.components[name]) s.components[name] = s.bin.map(() => null);
      const prev = s.components[name][i];
      s.components[name][i] = prev === null ? value : (prev * n + value) / (n + 1);
    }
    s.count[i] = n + 1;
    s.stage[i] = stage; s.eps[i] = eps;
    s.timestep[i] = Math.max(s.timestep[i], e.timestep || 0);
    s.wall[i] = Math.max(s.wall[i], s.stage_offsets[stage] + (e.wall_time || 0));
    const t = s.timeline;
    let j = t.bin.length - 1;
    while (j >= 0 && t.bin[j] === b && !(t.cell[j] === e.cell && t.eps_pick[j] === !!e.eps_pick)) j--;
    if (j >= 0 && t.bin[j] === b) t.count[j] += 1;
    else { t.bin.push(b); t.cell.push(e.cell); t.eps_pick.push(!!e.eps_pick); t.count.push(1); }
    s.last_index = e.index;
    s.episodes += 1;
    return true;
  }

  /** Rolling rate (%) of one outcome over about WINDOW episodes (ceil(WINDOW / width) bins). */
  function rolling(s, outcome) {
    const k = Math.max(1, Math.round(WINDOW / s.width));
    const out = [];
    let hits = 0, total = 0;
    for (let i = 0; i < s.bin.length; i++) {
      hits += s[outcome][i]; total += s.count[i];
      if (i >= k) { hits -= s[outcome][i - k]; total -= s.count[i - k]; }
      out.push(total ? (100 * hits) / total : null);
    }
    return out;
  }

  /** Each bin's position on the chosen axis: its first episode, or the timesteps / training seconds at its end. */
  function xs(s) {
    if (AXIS === "timestep" && s.timestep && s.timestep.length === s.bin.length) return s.timestep;
    if (AXIS === "wall" && s.wall && s.wall.length === s.bin.length) return s.wall;
    return s.bin.map((b) => b * s.width);
  }

  /** Where an episode index falls on the chosen axis (stage marks): the end of the bin before it. */
  function xOfEpisode(s, episode, stageIndex) {
    if (AXIS === "episode" || !s.bin) return episode;
    if (AXIS === "wall" && s.stage_offsets && s.stage_offsets[stageIndex] !== undefined) return s.stage_offsets[stageIndex];
    const x = xs(s);
    let i = s.bin.findIndex((b) => b * s.width >= episode);
    if (i < 0) i = s.bin.length;
    return i > 0 ? x[i - 1] : 0;
  }

  function layout(title, ytitle, extra) {
    return Object.assign({ // the legend sits above the plot, right of the title: it never covers the x-axis title
      title: { text: title, font: { size: 14 }, x: 0, xanchor: "left" }, uirevision: "keep",
      margin: { t: 56, r: 10, l: 50, b: 44 }, xaxis: { title: { text: AXES[AXIS] } }, yaxis: { title: { text: ytitle } },
      legend: { orientation: "h", x: 1, xanchor: "right", y: 1.02, yanchor: "bottom" }, height: 320,
    }, extra || {});
  }

  /** Stage boundaries as vertical lines (solid purple where the reward was revised) and a hover marker on each
   * naming the stage and its proposal; drawn on a hidden second y axis so they fit any chart's scale. */
  function withMarks(traces, lay, s) {
    const shown = (s.marks || []).filter((m) => m.stage_index > 0);
    if (!shown.length) return [traces, lay];
    const at = shown.map((m) => xOfEpisode(s, m.first_episode, m.stage_index));
    lay.shapes = shown.map((m, k) => ({
      type: "line", xref: "x", yref: "paper", x0: at[k], x1: at[k], y0: 0, y1: 1,
      line: m.reward_revised ? { color: "#7b1fa2", width: 1.5 } : { color: "#9aa3af", width: 1, dash: "dot" },
    }));
    lay.yaxis2 = { overlaying: "y", range: [0, 1], visible: false, fixedrange: true };
    const hover = {
      x: at, y: shown.map(() => 0.97), yaxis: "y2", type: "scatter", mode: "markers",
      marker: { symbol: "triangle-down", size: 8, color: shown.map((m) => (m.reward_revised ? "#7b1fa2" : "#9aa3af")) },
      hovertext: shown.map((m) => `stage ${m.stage_index}: proposal #${m.proposal_id}, ${m.cell || "cell ?"}` +
        (m.reward_revised ? ", reward revised" : "")),
      hoverinfo: "text", showlegend: false, name: "stages",
    };
    return [traces.concat([hover]), lay];
  }

  function react(id, traces, lay, s) {
    const [t, l] = withMarks(traces, lay, s);
    Plotly.react(id, t, l, CONFIG);
  }

  // No cloud actions in the toolbar: nothing on these pages is sent anywhere.
  const CONFIG = { responsive: true, displaylogo: false, showSendToCloud: false, showEditInChartStudio: false };

  function draw(s, ids) {
    if (!window.Plotly || s.bin.length === 0) return false;
    const x = xs(s);
    const per = s.width > 1 ? ` (bins of ${s.width} episodes)` : "";
    react(ids.outcomes, OUTCOMES.map((o) => ({
      x, y: rolling(s, o), name: `${o} %`, mode: "lines", line: { color: COLORS[o] },
    })), layout(`Outcomes, rolling ${WINDOW} episodes`, "%", { yaxis: { range: [0, 100], title: { text: "%" } } }), s);
    react(ids.ret, [{ x, y: s.ret, name: "return", mode: s.width > 1 || x.length > 300 ? "lines" : "lines+markers", marker: { size: 4 } }],
      layout(`Episode return${per}`, "return"), s);
    const names = Object.keys(s.components).sort();
    react(ids.components, names.map((n) => ({ x, y: s.components[n], name: n, mode: "lines", connectgaps: false })),
      layout(`Reward components, sum per episode${per}`, "value"), s);
    if (ids.curriculum) {
      const t = s.timeline;
      const at = new Map(s.bin.map((b, i) => [b, x[i]])); // timeline groups sit at their bin's position
      const pick = (flag) => {
        const idx = t.bin.map((_, i) => i).filter((i) => t.eps_pick[i] === flag);
        return {
          x: idx.map((i) => (at.has(t.bin[i]) ? at.get(t.bin[i]) : t.bin[i] * s.width)), y: idx.map((i) => t.cell[i]),
          text: idx.map((i) => `${t.count[i]} episode(s)`), mode: "markers", type: "scatter",
          name: flag ? "eps-greedy random pick" : "agents' choice",
          marker: flag ? { symbol: "x", size: 8, color: "#ef6c00" } : { symbol: "square", size: 7, color: "#2457c5" },
        };
      };
      react(ids.curriculum, [pick(false), pick(true)],
        layout("Curriculum cell over training", "", { yaxis: { type: "category", automargin: true } }), s);
    }
    if (ids.eps) {
      react(ids.eps, [{ x, y: s.eps, name: "eps", mode: "lines", line: { shape: "hv" } }],
        layout("Curriculum exploration eps", "eps", { yaxis: { range: [0, 1.05 * Math.max(0.3, ...s.eps)], title: { text: "eps" } } }), s);
    }
    return true;
  }

  /** Overlay runs ([{name, series}]), one trace per run: rolling success and collision rates, and the return. */
  function overlay(runs, ids) {
    if (!window.Plotly) return false;
    const traces = (fn) => runs.map((r) => ({ x: xs(r.series), y: fn(r.series), name: r.name, mode: "lines" }));
    const tall = { height: 320 };
    Plotly.react(ids.success, traces((s) => rolling(s, "success")), layout(`Success %, rolling ${WINDOW}`, "%", tall), CONFIG);
    Plotly.react(ids.collision, traces((s) => rolling(s, "collision")), layout(`Collision %, rolling ${WINDOW}`, "%", tall), CONFIG);
    Plotly.react(ids.ret, traces((s) => s.ret), layout("Episode return", "return", tall), CONFIG);
    return true;
  }

  /** Share of each outcome over the last `n` episodes (from the last bins). */
  function recentRates(s, n) {
    const tot = { success: 0, collision: 0, timeout: 0 }; let count = 0;
    for (let i = s.bin.length - 1; i >= 0 && count < n; i--) {
      for (const o of OUTCOMES) tot[o] += s[o][i];
      count += s.count[i];
    }
    return { count, ...Object.fromEntries(OUTCOMES.map((o) => [o, count ? (100 * tot[o]) / count : null])) };
  }

  const PALETTE = ["#1565c0", "#2e7d32", "#c62828", "#6a1b9a", "#ef6c00", "#00838f", "#5d4037", "#ad1457"];

  /** Experiment curves: per group the mean success % over seeds, with its interval as a shaded band. */
  function bands(curves, id) {
    if (!window.Plotly) return false;
    const traces = [];
    curves.forEach((c, k) => {
      const color = PALETTE[k % PALETTE.length];
      const name = `${c.label} · ${c.algorithm.toUpperCase()} · ${c.scenario}`;
      const banded = c.episodes.map((x, i) => [x, c.low[i], c.high[i]]).filter((p) => p[1] !== null);
      if (banded.length) {
        traces.push({
          x: banded.map((p) => p[0]).concat(banded.map((p) => p[0]).reverse()),
          y: banded.map((p) => p[2]).concat(banded.map((p) => p[1]).reverse()),
          fill: "toself", fillcolor: color + "22", line: { width: 0 }, hoverinfo: "skip",
          showlegend: false, legendgroup: name, name: `${name} 95% band`,
        });
      }
      traces.push({
        x: c.episodes, y: c.mean, name, mode: "lines+markers", legendgroup: name,
        line: { color }, marker: { size: 4 }, customdata: c.seeds, hovertemplate: "%{y:.1f}% (%{customdata} seeds)",
      });
    });
    Plotly.react(id, traces, layout("Training success % per 100 episodes (mean over seeds, 95% band)", "%", { height: 360 }), CONFIG);
    return true;
  }

  /** The rolling window of the outcome curves, in episodes (the run page's smoothing select). */
  function setWindow(episodes) { WINDOW = Math.max(1, Math.round(episodes)); }

  /** The x axis of the training charts: "episode", "timestep" or "wall" (the pages' axis select). */
  function setAxis(axis) { AXIS = Object.prototype.hasOwnProperty.call(AXES, axis) ? axis : "episode"; }

  /** Wire an axis <select>: restore the saved choice, redraw on change. */
  function bindAxis(select, redraw) {
    if (!select) return;
    const saved = localStorage.getItem("lf-axis");
    if (saved && [...select.options].some((o) => o.value === saved)) select.value = saved;
    setAxis(select.value);
    select.addEventListener("change", () => { localStorage.setItem("lf-axis", select.value); setAxis(select.value); redraw(); });
  }

  window.LFCharts = Object.freeze({
    emptySeries, addEpisode, rolling, draw, overlay, bands, xs, recentRates, setWindow, window: () => WINDOW,
    setAxis, bindAxis, axis: () => AXIS,
  });
})();

// Episode replay: record an episode of a stage's checkpoint (or of a reward candidate's short-evaluation
// policy), then animate it bird's-eye on a canvas (lanes, ego in blue, other vehicles grey, the chosen
// waypoint orange) with a timeline slider; or put two episodes side by side, play them in sync and mark
// the better one with optional tags (stored as the reviewer's preference, read by the agents).
(function () {
  "use strict";
  const $ = (id) => document.getElementById(id);
  const runId = $("run").dataset.runId;
  if (!$("replay-canvas")) return;
  const post = (path, body) => window.LFApi.json("POST", path, body, "try again when back online");
  let shown = [], frame = 0, timer = null; // shown: one or two {replay, bounds, canvas}

  function bounds(data) {
    const xs = [], ys = [];
    for (const lane of data.lanes) for (const [x, y] of lane.points) { xs.push(x); ys.push(y); }
    return { x0: Math.min(...xs) - 5, x1: Math.max(...xs) + 5, y0: Math.min(...ys) - 8, y1: Math.max(...ys) + 8 };
  }

  function drawOne(view, at) {
    const d = view.replay.data, b = view.bounds, canvas = view.canvas, ctx = canvas.getContext("2d");
    const i = Math.min(at, d.frames.length - 1); // the shorter episode holds its last frame
    const f = d.frames[i];
    const w = canvas.clientWidth || canvas.width;
    canvas.width = w;
    const scale = Math.min(w / (b.x1 - b.x0), 2000);
    canvas.height = Math.max(120, Math.min(400, (b.y1 - b.y0) * scale));
    const sy = canvas.height / (b.y1 - b.y0);
    const px = (x) => (x - b.x0) * scale, py = (y) => (y - b.y0) * sy;
    ctx.fillStyle = "#f4f6f9"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    for (const lane of d.lanes) { // lane surface, then its centre line
      ctx.strokeStyle = "#d5dae2"; ctx.lineWidth = lane.width * sy; ctx.lineCap = "butt";
      ctx.beginPath(); lane.points.forEach(([x, y], k) => (k ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y)))); ctx.stroke();
      ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 1; ctx.setLineDash([6, 6]);
      ctx.beginPath(); lane.points.forEach(([x, y], k) => (k ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y)))); ctx.stroke();
      ctx.setLineDash([]);
    }
    const car = ([x, y, heading], color) => {
      ctx.save(); ctx.translate(px(x), py(y)); ctx.rotate(heading);
      ctx.fillStyle = color; ctx.fillRect(-d.vehicle.length / 2 * scale, -d.vehicle.width / 2 * sy, d.vehicle.length * scale, d.vehicle.width * sy);
      ctx.restore();
    };
    for (const o of f.others) car(o, "#6b7280");
    car(f.ego, "#2457c5");
    if (f.waypoint) {
      ctx.fillStyle = "#ef6c00"; ctx.beginPath(); ctx.arc(px(f.waypoint[0]), py(f.waypoint[1]), 4, 0, 2 * Math.PI); ctx.fill();
    }
    canvas.dataset.frame = String(i);
    return { d, f, i };
  }

  function length() { return Math.max(...shown.map((v) => v.replay.data.frames.length)); }

  function draw() {
    const parts = shown.map((v) => drawOne(v, frame));
    $("replay-slider").value = String(frame);
    const { d, f, i } = parts[0];
    $("replay-frame").textContent = shown.length > 1
      ? `frame ${frame} / ${length() - 1} · t = ${(frame * d.dt).toFixed(1)} s`
      : `frame ${i} / ${d.frames.length - 1} · t = ${(i * d.dt).toFixed(1)} s · ego ${f.ego[3].toFixed(1)} m/s` +
        (i === d.frames.length - 1 ? ` · ${d.outcome}` : "");
  }

  function stop() { clearInterval(timer); timer = null; $("replay-play").textContent = "Play"; }
  function play() {
    if (timer) { stop(); return; }
    if (frame >= length() - 1) frame = 0;
    $("replay-play").textContent = "Pause";
    timer = setInterval(() => {
      if (frame >= length() - 1) { stop(); return; }
      frame += 1; draw();
    }, Math.max(40, 1000 * shown[0].replay.data.dt / 2)); // twice real time
  }

  async function load(id) {
    const res = await window.LFApi.json("GET", `/api/replays/${id}`, null, "the server is not reachable");
    if (!res.ok) { $("replay-error").textContent = `could not load replay ${id}: ${window.LFApi.describe(res)}`; return null; }
    return res.data;
  }

  async function show(ids) {
    stop();
    const replays = await Promise.all(ids.map(load));
    if (replays.some((r) => !r)) return;
    const canvases = [$("replay-canvas"), $("replay-canvas-2")];
    shown = replays.map((replay, k) => ({ replay, bounds: bounds(replay.data), canvas: canvases[k] }));
    replays.forEach((r, k) => { $(`replay-caption-${k}`).textContent = ids.length > 1 ? `${k ? "Right (bottom)" : "Left (top)"}: ${r.label}` : r.label; });
    frame = 0;
    $("replay-viewer").hidden = false;
    $("replay-second").hidden = ids.length < 2;
    $("prefer-form").hidden = ids.length < 2;
    $("replay-slider").max = String(length() - 1);
    $("replay-canvas").dataset.replayId = String(ids[0]);
    draw();
  }

  function addToList(r) {
    const li = document.createElement("li");
    const b = document.createElement("button");
    b.type = "button"; b.className = "link replay-open"; b.dataset.replayId = r.id; b.textContent = r.label;
    li.appendChild(b); $("replay-list").appendChild(li);
    for (const side of ["compare-left", "compare-right"]) {
      const opt = document.createElement("option"); opt.value = r.id; opt.textContent = r.label; $(side).appendChild(opt);
    }
  }

  async function prefer(leftIsBetter) {
    const [left, right] = shown.map((v) => v.replay.id);
    const typed = ($("prefer-tags").value || "").split(",").map((t) => t.trim()).filter(Boolean);
    const tags = [...document.querySelectorAll(".prefer-tag:checked")].map((c) => c.value).concat(typed);
    const body = { better: leftIsBetter ? left : right, worse: leftIsBetter ? right : left, tags, comment: $("prefer-comment").value };
    const res = await post(`/api/runs/${runId}/preferences`, body);
    $("prefer-result").textContent = res.ok ? `Stored: ${leftIsBetter ? "left" : "right"} is better.` : window.LFApi.describe(res);
    if (res.ok && window.LFRunPage) await window.LFRunPage.refresh();
  }

  // Enter in a field of the form records nothing and must not navigate (the button records).
  $("replay-form").addEventListener("submit", (ev) => ev.preventDefault());
  $("replay-record").addEventListener("click", async () => {
    const btn = $("replay-record");
    $("replay-error").textContent = "";
    btn.disabled = true; btn.textContent = "Recording…";
    try {
      const body = { stage_index: Number($("replay-stage").value), seed: Number($("replay-seed").value) };
      if ($("replay-cell").value) body.cell = $("replay-cell").value;
      const policy = $("replay-policy") && $("replay-policy").value;
      if (policy) { const [p, c] = policy.split(":"); body.proposal_id = Number(p); body.candidate = Number(c); delete body.stage_index; }
      const res = await post(`/api/runs/${runId}/replays`, body);
      if (!res.ok) { $("replay-error").textContent = window.LFApi.describe(res); return; }
      addToList(res.data);
      await show([res.data.id]);
    } finally {
      btn.disabled = false; btn.textContent = "Record an episode";
    }
  });
  $("replay-list").addEventListener("click", (ev) => {
    const b = ev.target.closest(".replay-open");
    if (b) show([b.dataset.replayId]);
  });
  $("compare-open").addEventListener("click", () => {
    const left = $("compare-left").value, right = $("compare-right").value;
    $("replay-error").textContent = !left || !right ? "choose two episodes to compare"
      : left === right ? "choose two different episodes" : "";
    if (left && right && left !== right) show([left, right]);
  });
  if ($("prefer-left")) {
    $("prefer-left").addEventListener("click", () => prefer(true));
    $("prefer-right").addEventListener("click", () => prefer(false));
  }
  $("replay-play").addEventListener("click", play);
  $("replay-slider").addEventListener("input", (ev) => { stop(); frame = Number(ev.target.value); draw(); });
})();

// Episode replay: record an episode of a stage's checkpoint, then animate it bird's-eye on a canvas
// (lanes, ego in blue, other vehicles grey, the chosen waypoint orange) with a timeline slider.
(function () {
  "use strict";
  const $ = (id) => document.getElementById(id);
  const runId = $("run").dataset.runId;
  const canvas = $("replay-canvas");
  if (!canvas) return;
  const ctx = canvas.getContext("2d");
  let replay = null, frame = 0, timer = null;

  function bounds(data) {
    const xs = [], ys = [];
    for (const lane of data.lanes) for (const [x, y] of lane.points) { xs.push(x); ys.push(y); }
    return { x0: Math.min(...xs) - 5, x1: Math.max(...xs) + 5, y0: Math.min(...ys) - 8, y1: Math.max(...ys) + 8 };
  }

  function draw() {
    const d = replay.data, b = replay.bounds, f = d.frames[frame];
    const w = canvas.clientWidth || canvas.width;
    canvas.width = w;
    const scale = Math.min(w / (b.x1 - b.x0), 2000);
    canvas.height = Math.max(120, Math.min(400, (b.y1 - b.y0) * scale));
    const sy = canvas.height / (b.y1 - b.y0);
    const px = (x) => (x - b.x0) * scale, py = (y) => (y - b.y0) * sy;
    ctx.fillStyle = "#f4f6f9"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    for (const lane of d.lanes) { // lane surface, then its centre line
      ctx.strokeStyle = "#d5dae2"; ctx.lineWidth = lane.width * sy; ctx.lineCap = "butt";
      ctx.beginPath(); lane.points.forEach(([x, y], i) => (i ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y)))); ctx.stroke();
      ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 1; ctx.setLineDash([6, 6]);
      ctx.beginPath(); lane.points.forEach(([x, y], i) => (i ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y)))); ctx.stroke();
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
    $("replay-slider").value = String(frame);
    $("replay-frame").textContent =
      `frame ${frame} / ${d.frames.length - 1} · t = ${(frame * d.dt).toFixed(1)} s · ego ${f.ego[3].toFixed(1)} m/s` +
      (frame === d.frames.length - 1 ? ` · ${d.outcome}` : "");
    canvas.dataset.frame = String(frame);
  }

  function stop() { clearInterval(timer); timer = null; $("replay-play").textContent = "Play"; }
  function play() {
    if (timer) { stop(); return; }
    if (frame >= replay.data.frames.length - 1) frame = 0;
    $("replay-play").textContent = "Pause";
    timer = setInterval(() => {
      if (frame >= replay.data.frames.length - 1) { stop(); return; }
      frame += 1; draw();
    }, Math.max(40, 1000 * replay.data.dt / 2)); // twice real time
  }

  async function open(id) {
    stop();
    const res = await fetch(`/api/replays/${id}`).catch(() => null);
    if (!res) { $("replay-error").textContent = `could not load replay ${id}: the server is not reachable`; return; }
    if (!res.ok) { $("replay-error").textContent = `could not load replay ${id} (${res.status})`; return; }
    replay = await res.json();
    replay.bounds = bounds(replay.data);
    frame = 0;
    $("replay-viewer").hidden = false;
    $("replay-slider").max = String(replay.data.frames.length - 1);
    canvas.dataset.replayId = String(id);
    draw();
  }

  function addToList(r) {
    const li = document.createElement("li");
    const b = document.createElement("button");
    b.type = "button"; b.className = "link replay-open"; b.dataset.replayId = r.id;
    b.textContent = `#${r.id} · stage ${r.stage_index} · ${r.cell} · seed ${r.seed} · ${r.outcome} · ${r.frames} frames`;
    li.appendChild(b); $("replay-list").appendChild(li);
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
      const res = await fetch(`/api/runs/${runId}/replays`, {
        method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
      }).catch(() => null);
      if (!res) { $("replay-error").textContent = "the server is not reachable: try again when back online"; return; }
      const data = await res.json().catch(() => ({}));
      if (!res.ok) {
        $("replay-error").textContent = typeof data.detail === "string" ? data.detail
          : (data.detail || []).map((d) => `${d.loc.slice(-1)[0]}: ${d.msg}`).join("; ") || `failed (${res.status})`;
        return;
      }
      addToList(data);
      await open(data.id);
    } finally {
      btn.disabled = false; btn.textContent = "Record an episode";
    }
  });
  $("replay-list").addEventListener("click", (ev) => {
    const b = ev.target.closest(".replay-open");
    if (b) open(b.dataset.replayId);
  });
  $("replay-play").addEventListener("click", play);
  $("replay-slider").addEventListener("input", (ev) => { stop(); frame = Number(ev.target.value); draw(); });
})();

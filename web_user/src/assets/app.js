"use strict";
// The web user's page: draws the map, the presented path and the person's edits on a canvas,
// and speaks the JSON messages of web_user/src/page.rs over the WebSocket. No libraries.
(function () {
  const token = new URLSearchParams(location.search).get("token") || "";
  const withToken = (p) => p + (p.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token);
  const $ = (id) => document.getElementById(id);
  const canvas = $("map");
  const ctx = canvas.getContext("2d");
  const HEADING = [[1, 0], [0, -1], [-1, 0], [0, 1]]; // east, north (toward row 0), west, south

  const S = {
    info: null, role: null, present: null, done: false, connected: false,
    mapImg: null, weightsImg: null, weightsFor: null, showWeights: false, cell: 10,
    prefsImg: null, showPrefs: true, reconnectDelay: 250,
    via: [], stroke: null, selected: -1, undo: [],
    drag: null, press: null,
    seq: 0, inFlight: false, dirty: false, preview: null, previewError: null, previewSeq: -1,
    submitWhenReady: false, shownAt: 0, submittedAt: null, answering: false,
  };
  // For tests and curious people: the state, the timings measured here, and cell → page
  // coordinates.
  const lfc = {
    state: S, ws: null, draws: 0, reconnects: 0, messageBytes: {},
    timings: { firstDrawMs: null, submitToDrawnMs: [], previewMs: [] },
    cellToClient(col, row) {
      const r = canvas.getBoundingClientRect();
      const sx = r.width / canvas.width, sy = r.height / canvas.height;
      return { x: Math.round(r.left + (col + 0.5) * S.cell * sx), y: Math.round(r.top + (row + 0.5) * S.cell * sy) };
    },
  };
  window.lfc = lfc;

  function setError(text) { $("error").textContent = text || ""; }
  const canControl = () => S.connected && S.role === "control" && S.present && !S.answering && !S.done;

  // ---- the connection ----
  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(proto + "//" + location.host + withToken("/ws"));
    lfc.ws = ws;
    ws.onopen = () => { S.connected = true; S.reconnectDelay = 250; };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch (e) { setError("a message from the server could not be read"); return; }
      const n = typeof ev.data === "string" ? ev.data.length : 0;
      lfc.messageBytes[m.type] = Math.max(lfc.messageBytes[m.type] || 0, n);
      handle(m);
    };
    ws.onclose = () => {
      if (lfc.ws !== ws) return;
      S.connected = false;
      updateControls();
      if (S.done) { $("status").textContent = "the run has ended"; return; }
      // A dropped connection: try again by itself, waiting longer each time (up to 4 s).
      $("status").textContent = "connection lost: reconnecting…";
      const delay = S.reconnectDelay;
      S.reconnectDelay = Math.min(4000, delay * 2);
      setTimeout(() => { if (!S.done && lfc.ws === ws) { lfc.reconnects += 1; connect(); } }, delay);
    };
  }
  function send(obj) {
    if (lfc.ws && lfc.ws.readyState === WebSocket.OPEN) { lfc.ws.send(JSON.stringify(obj)); return true; }
    setError("not connected: reconnecting…");
    return false;
  }

  function handle(m) {
    if (m.role) setRole(m.role);
    switch (m.type) {
      case "hello": return onHello(m);
      case "present": return onPresent(m);
      case "waiting": return onWaiting(m);
      case "done": return onDone(m);
      case "preview": return onPreview(m);
      case "answered": return;
      case "error": setError(m.message); S.answering = false; updateControls(); return;
      default: setError("unknown message from the server: " + m.type);
    }
  }

  function setRole(role) {
    S.role = role;
    const el = $("role");
    el.textContent = role === "view" ? "read-only: this session is in use in another tab" : "";
    el.className = role;
    updateControls();
  }

  function onHello(m) {
    S.info = m;
    S.cell = Math.max(1, Math.floor(Math.min(960 / m.width, 640 / m.height)));
    canvas.width = m.width * S.cell;
    canvas.height = m.height * S.cell;
    const img = new Image();
    img.onload = () => { S.mapImg = img; draw(); };
    img.src = withToken("map.png");
    if (m.study) {
      const box = $("study");
      box.hidden = false;
      $("study-cells").textContent = m.study.instruction.cells;
      $("study-motions").textContent = m.study.instruction.motions;
      $("show-prefs-label").hidden = false;
      $("show-prefs").checked = S.showPrefs;
      const p = new Image();
      p.onload = () => { S.prefsImg = p; draw(); };
      p.src = withToken(m.study.url);
    }
    draw();
  }

  function resetEdit() {
    S.via = []; S.stroke = null; S.selected = -1; S.undo = []; S.drag = null; S.press = null;
    S.preview = null; S.previewError = null; S.dirty = false; S.submitWhenReady = false;
  }

  function onPresent(m) {
    const fresh = !S.present || S.present.id !== m.id;
    S.present = m; S.answering = false;
    if (fresh) { resetEdit(); S.shownAt = performance.now(); setError(""); }
    loadWeights(m.weights.url, m.id);
    const k = m.iteration, K = m.iterations;
    $("status").textContent = K ? `iteration ${k} of ${K} · ${Math.max(0, K - k)} left after this one` : `iteration ${k}`;
    $("info").textContent = `The robot's path from the green start to the red goal (cost ${m.cost.toFixed(2)}). ` +
      `Accept it, or correct the part you dislike. So far: ${m.tally.corrected} corrected, ${m.tally.accepted} accepted.`;
    $("legend").textContent = `cell weights: green ${m.weights.low.toFixed(2)} (preferred) … red ${m.weights.high.toFixed(2)} (avoided)`;
    drawMotions(m.u);
    draw();
    if (S.submittedAt !== null) {
      lfc.timings.submitToDrawnMs.push(performance.now() - S.submittedAt);
      S.submittedAt = null;
    }
    updateControls();
  }

  function onWaiting(m) {
    S.present = null; S.answering = false; resetEdit();
    $("status").textContent = "the robot is learning from your answer and planning…";
    $("info").textContent = `So far: ${m.tally.corrected} corrected, ${m.tally.accepted} accepted.`;
    draw(); updateControls();
  }

  function onDone(m) {
    S.done = true; S.present = null; resetEdit();
    $("status").textContent = "the run has ended";
    $("info").textContent = "";
    const f = m.final_weights;
    $("summary").textContent = `Thank you. Corrections given: ${m.tally.corrected}; paths accepted: ${m.tally.accepted}. ` +
      (f ? "The map shows what the robot learned: its final cell weights." : "The map shows the cell weights the robot last planned with.");
    if (f) $("legend").textContent = `final cell weights: green ${f.low.toFixed(2)} (preferred) … red ${f.high.toFixed(2)} (avoided)`;
    S.showWeights = true; $("show-weights").checked = true;
    S.showPrefs = false; $("show-prefs").checked = false;
    if (f) loadWeights(f.png, "final"); else loadWeights("weights.png", "last");
    draw(); updateControls();
  }

  function loadWeights(url, key) {
    if (S.weightsFor === key) return;
    S.weightsFor = key;
    const img = new Image();
    img.onload = () => { if (S.weightsFor === key) { S.weightsImg = img; draw(); } };
    img.src = url.startsWith("data:") ? url : withToken(url);
  }

  function drawMotions(u) {
    const box = $("motions");
    box.textContent = "";
    const prims = (S.info && S.info.primitives) || [];
    const max = Math.max(...u, 1e-9);
    u.forEach((x, l) => {
      const p = prims[l] || { name: "#" + l, class: "" };
      const row = document.createElement("div");
      row.className = "bar " + p.class;
      const name = document.createElement("span"); name.className = "name"; name.textContent = p.name;
      const fill = document.createElement("span"); fill.className = "fill"; fill.style.width = (8 * x / max) + "em";
      const val = document.createElement("span"); val.textContent = x.toFixed(2);
      row.append(name, fill, val);
      box.append(row);
    });
  }

  // ---- edits ----
  function currentEdit() {
    if (S.stroke && S.stroke.length > 1) return { stroke: S.stroke.map((p) => [p[0], p[1]]) };
    if (S.via.length) return { via: S.via.map((c) => [c[0], c[1]]) };
    return null;
  }
  function pushUndo() { S.undo.push({ via: S.via.map((c) => c.slice()), stroke: S.stroke ? S.stroke.slice() : null }); }
  function undo() {
    if (!canControl() || !S.undo.length) return;
    const u = S.undo.pop(); S.via = u.via; S.stroke = u.stroke; S.selected = -1;
    requestPreview();
  }
  function clearEdit() {
    if (!canControl()) return;
    pushUndo(); S.via = []; S.stroke = null; S.selected = -1; requestPreview();
  }

  function requestPreview() {
    S.preview = null; S.previewError = null;
    S.seq += 1;
    if (!currentEdit()) { setError(""); S.submitWhenReady = false; draw(); return; }
    if (S.inFlight) S.dirty = true; else sendPreview();
    draw();
  }
  function sendPreview() {
    const edit = currentEdit();
    if (!edit) return;
    S.inFlight = true; S.dirty = false;
    if (!send({ type: "preview", seq: S.seq, edit })) S.inFlight = false;
  }
  function onPreview(m) {
    S.inFlight = false;
    if (typeof m.ms === "number") lfc.timings.previewMs.push(m.ms);
    if (m.seq === S.seq) {
      S.previewSeq = m.seq;
      if (m.ok) { S.preview = m; S.previewError = null; setError(""); }
      else { S.preview = null; S.previewError = m.reason; setError("This correction cannot be sent: " + m.reason); }
      if (S.submitWhenReady) { S.submitWhenReady = false; submit(); }
    }
    if (S.dirty) sendPreview();
    draw();
  }

  function submit() {
    if (!canControl()) return;
    const edit = currentEdit();
    if (!edit) { setError("Nothing to submit: add via-points or draw a path first (or Accept)."); return; }
    if (S.previewSeq !== S.seq || S.inFlight || S.dirty) { S.submitWhenReady = true; return; }
    if (!S.preview) { setError("Not sent: " + (S.previewError || "the correction snaps to no path")); return; }
    S.submittedAt = performance.now();
    S.answering = true;
    send({ type: "submit", id: S.present.id, edit, page_ms: performance.now() - S.shownAt });
    updateControls();
  }
  function accept() {
    if (!canControl()) return;
    S.submittedAt = performance.now();
    S.answering = true;
    send({ type: "accept", id: S.present.id, page_ms: performance.now() - S.shownAt });
    updateControls();
  }

  // ---- pointer and keys ----
  function toCell(ev) {
    const r = canvas.getBoundingClientRect();
    return [(ev.clientX - r.left) * canvas.width / r.width / S.cell, (ev.clientY - r.top) * canvas.height / r.height / S.cell];
  }
  const cellOf = (p) => [Math.floor(p[0]), Math.floor(p[1])];
  function nearestVia(p, within) {
    let best = -1, bestD = within;
    S.via.forEach((c, i) => {
      const d = Math.hypot(c[0] + 0.5 - p[0], c[1] + 0.5 - p[1]);
      if (d <= bestD) { best = i; bestD = d; }
    });
    return best;
  }

  canvas.addEventListener("mousedown", (ev) => {
    if (!canControl() || ev.button !== 0) return;
    canvas.focus();
    const p = toCell(ev);
    const i = nearestVia(p, 0.8);
    if (i >= 0) { S.drag = { index: i, moved: false }; S.selected = i; draw(); return; }
    S.press = { x: ev.clientX, y: ev.clientY, p, stroking: false };
  });
  canvas.addEventListener("mousemove", (ev) => {
    if (!canControl()) return;
    const p = toCell(ev);
    if (S.drag) {
      const c = cellOf(p), old = S.via[S.drag.index];
      if (c[0] !== old[0] || c[1] !== old[1]) {
        if (!S.drag.moved) { pushUndo(); S.drag.moved = true; }
        S.via[S.drag.index] = c;
        requestPreview();
      }
      return;
    }
    if (S.press) {
      if (!S.press.stroking && Math.hypot(ev.clientX - S.press.x, ev.clientY - S.press.y) > 6) {
        pushUndo(); S.press.stroking = true; S.via = []; S.selected = -1; S.stroke = [S.press.p];
      }
      if (S.press.stroking) { S.stroke.push(p); draw(); }
    }
  });
  window.addEventListener("mouseup", () => {
    if (S.drag) { S.drag = null; return; }
    if (!S.press) return;
    const press = S.press; S.press = null;
    if (!canControl()) return;
    if (press.stroking) { requestPreview(); return; }
    pushUndo(); S.stroke = null;
    S.via.push(cellOf(press.p)); S.selected = S.via.length - 1;
    requestPreview();
  });
  canvas.addEventListener("contextmenu", (ev) => {
    ev.preventDefault();
    if (!canControl()) return;
    const i = nearestVia(toCell(ev), 0.8);
    if (i >= 0) { pushUndo(); S.via.splice(i, 1); S.selected = -1; requestPreview(); }
  });
  document.addEventListener("keydown", (ev) => {
    if (ev.target && ev.target.tagName === "INPUT") return;
    if (ev.key === "Enter") { ev.preventDefault(); submit(); }
    else if (ev.key === "a" || ev.key === "A") accept();
    else if (ev.key === "z" || ev.key === "Z") undo();
    else if (ev.key === "Delete" || ev.key === "Backspace") {
      if (!canControl() || !S.via.length) return;
      ev.preventDefault();
      const i = S.selected >= 0 && S.selected < S.via.length ? S.selected : S.via.length - 1;
      pushUndo(); S.via.splice(i, 1); S.selected = -1; requestPreview();
    }
  });
  $("accept").onclick = accept;
  $("submit").onclick = submit;
  $("undo").onclick = undo;
  $("clear").onclick = clearEdit;
  $("show-weights").onchange = (ev) => { S.showWeights = ev.target.checked; draw(); };
  $("show-prefs").onchange = (ev) => { S.showPrefs = ev.target.checked; draw(); };

  function updateControls() {
    const on = canControl();
    ["accept", "submit", "undo", "clear"].forEach((id) => { $(id).disabled = !on; });
  }

  // ---- drawing ----
  function polyline(points, colour, width, dash) {
    if (!points || points.length < 2) return;
    const c = S.cell;
    ctx.save();
    ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.lineJoin = "round"; ctx.lineCap = "round";
    ctx.setLineDash(dash || []);
    ctx.beginPath();
    ctx.moveTo(points[0][0] * c, points[0][1] * c);
    for (const p of points.slice(1)) ctx.lineTo(p[0] * c, p[1] * c);
    ctx.stroke();
    ctx.restore();
  }
  function marker(pose, colour) {
    if (!pose) return;
    const c = S.cell, x = (pose.col + 0.5) * c, y = (pose.row + 0.5) * c;
    const [dx, dy] = HEADING[pose.heading];
    const r = Math.max(4, c * 0.6);
    ctx.save();
    ctx.fillStyle = colour; ctx.strokeStyle = "#000"; ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(x + dx * r, y + dy * r);
    ctx.lineTo(x - dx * r * 0.6 - dy * r * 0.7, y - dy * r * 0.6 + dx * r * 0.7);
    ctx.lineTo(x - dx * r * 0.6 + dy * r * 0.7, y - dy * r * 0.6 - dx * r * 0.7);
    ctx.closePath(); ctx.fill(); ctx.stroke();
    ctx.restore();
  }
  function draw() {
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.imageSmoothingEnabled = false;
    if (S.mapImg) ctx.drawImage(S.mapImg, 0, 0, canvas.width, canvas.height);
    if (S.showPrefs && S.prefsImg) ctx.drawImage(S.prefsImg, 0, 0, canvas.width, canvas.height);
    if (S.showWeights && S.weightsImg) ctx.drawImage(S.weightsImg, 0, 0, canvas.width, canvas.height);
    const w = Math.max(2, S.cell / 4);
    if (S.present) {
      polyline(S.present.path, "#1d3557", w);
      if (S.preview) polyline(S.preview.path, "#f77f00", w, [w * 2, w * 1.5]);
      if (S.stroke) polyline(S.stroke, "#7b2cbf", Math.max(1.5, w / 2));
      S.via.forEach((v, i) => {
        const x = (v[0] + 0.5) * S.cell, y = (v[1] + 0.5) * S.cell;
        ctx.beginPath(); ctx.fillStyle = i === S.selected ? "#ff006e" : "#d62828";
        ctx.arc(x, y, Math.max(3, S.cell * 0.4), 0, 2 * Math.PI); ctx.fill();
        if (S.cell >= 12) { ctx.fillStyle = "#fff"; ctx.font = `${Math.floor(S.cell * 0.6)}px sans-serif`; ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText(String(i + 1), x, y); }
      });
      marker(S.present.start, "#2a9d8f");
      marker(S.present.goal, "#e63946");
    }
    lfc.draws += 1;
    if (S.mapImg && lfc.timings.firstDrawMs === null) lfc.timings.firstDrawMs = performance.now();
  }

  updateControls();
  connect();
})();

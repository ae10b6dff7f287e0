// ecosim replay page: draws the world at time t from the embedded records (no network).
// Same symbols and style table as ecosim/replay/draw.py (see ecosim/replay/style.py).
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("replay-data").textContent);
  const S = D.style, W = D.world, V = D.view;

  function decode(b64, Type) {
    const bin = atob(b64), n = bin.length, u8 = new Uint8Array(n);
    for (let i = 0; i < n; i++) u8[i] = bin.charCodeAt(i);
    return new Type(u8.buffer);
  }
  const times = decode(D.times, Float64Array), starts = decode(D.starts, Int32Array);
  const C = {
    kind: decode(D.cols.kind, Uint8Array), id: decode(D.cols.id, Int32Array),
    x: decode(D.cols.x, Uint16Array), y: decode(D.cols.y, Uint16Array),
    flags: decode(D.cols.flags, Uint8Array), swarm: decode(D.cols.swarm, Int32Array),
    charge: decode(D.cols.charge, Uint8Array), state: decode(D.cols.state, Int8Array),
    action: decode(D.cols.action, Int8Array),
  };
  const SUPPORT = ["ground", "tower", "wire"];
  const canvas = document.getElementById("view"), ctx = canvas.getContext("2d");
  const slider = document.getElementById("time"), clock = document.getElementById("clock");
  const playBtn = document.getElementById("play"), speedSel = document.getElementById("speed");
  const trackSel = document.getElementById("track"), readout = document.getElementById("readout");
  const rgb = (c) => `rgb(${c[0]},${c[1]},${c[2]})`;
  const palette = (s) => S.palette[((s % S.palette.length) + S.palette.length) % S.palette.length];
  const px = (x) => V.margin + x * V.scale;
  const py = (y) => V.margin + (W.height - y) * V.scale;
  const qx = (i) => px(C.x[i] / 65535 * W.width);
  const qy = (i) => py(C.y[i] / 65535 * W.height);
  const len = (m) => Math.max(1, Math.round(m * V.scale));

  // backgrounds drawn by the Python drawer
  const bg = {};
  let pending = 0;
  for (const k of Object.keys(D.backgrounds)) {
    const img = new Image();
    pending++;
    img.onload = () => { if (--pending === 0) ready(); };
    img.src = D.backgrounds[k];
    bg[k] = img;
  }

  function sampleAt(t) {  // last sample at or before t
    let lo = 0, hi = times.length - 1;
    if (t < times[0]) return 0;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (times[mid] <= t + 1e-9) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function countUpTo(arr, t) {  // arr sorted: how many entries <= t
    let lo = 0, hi = arr.length;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (arr[mid] <= t) lo = mid + 1; else hi = mid; }
    return lo;
  }
  const E = D.events;
  const strikeT = E.strikes.map((e) => e[0]), attackT = E.attacks.map((e) => e[0]);
  const deathT = E.deaths.map((e) => e[0]), epT = E.episodes.map((e) => e[0]);
  const inStorm = (t) => E.storms.some((s) => s[0] <= t && t < s[1]);
  const daylight = (t) => Math.max(0, -Math.cos(2 * Math.PI * (W.startPhase + t / W.dayLength)));

  // swarm centre per sample, for the track of one swarm
  const swarmIds = new Set();
  for (let i = 0; i < C.swarm.length; i++) if (C.swarm[i] >= 0) swarmIds.add(C.swarm[i]);
  [...swarmIds].sort((a, b) => a - b).forEach((s) => {
    const o = document.createElement("option"); o.value = s; o.textContent = `swarm ${s}`; trackSel.appendChild(o);
  });
  const trackCache = new Map();
  function trackOf(s) {
    if (trackCache.has(s)) return trackCache.get(s);
    const out = [];
    for (let k = 0; k < times.length; k++) {
      let sx = 0, sy = 0, n = 0;
      for (let i = starts[k]; i < starts[k + 1]; i++) if (C.kind[i] === 0 && C.swarm[i] === s) { sx += qx(i); sy += qy(i); n++; }
      out.push(n ? [times[k], sx / n, sy / n] : null);
    }
    trackCache.set(s, out);
    return out;
  }

  const state = { t: D.start, playing: false, speed: D.speed, hover: -1, track: -1, frames: 0 };
  window.replay = { state, data: D, sampleAt, times, starts, cols: C, toPixel: (x, y) => [px(x), py(y)] };

  function symbol(c, r, sup, colour, filled) {
    const rad = S.bot_radius;
    ctx.beginPath();
    if (sup === 2) { ctx.moveTo(c, r - rad - 1); ctx.lineTo(c + rad + 1, r); ctx.lineTo(c, r + rad + 1); ctx.lineTo(c - rad - 1, r); ctx.closePath(); }
    else if (sup === 1) { ctx.moveTo(c, r - rad - 1); ctx.lineTo(c + rad + 1, r + rad); ctx.lineTo(c - rad - 1, r + rad); ctx.closePath(); }
    else ctx.arc(c, r, rad, 0, 2 * Math.PI);
    if (filled) { ctx.fillStyle = rgb(colour); ctx.fill(); } else { ctx.strokeStyle = rgb(colour); ctx.lineWidth = 1; ctx.stroke(); }
  }
  function circle(c, r, rad, colour, width) {
    ctx.beginPath(); ctx.arc(c, r, rad, 0, 2 * Math.PI);
    if (width < 0) { ctx.fillStyle = rgb(colour); ctx.fill(); } else { ctx.strokeStyle = rgb(colour); ctx.lineWidth = width; ctx.stroke(); }
  }
  function cross(c, r, colour, s, width) {
    ctx.strokeStyle = rgb(colour); ctx.lineWidth = width; ctx.beginPath();
    ctx.moveTo(c - s, r - s); ctx.lineTo(c + s, r + s); ctx.moveTo(c - s, r + s); ctx.lineTo(c + s, r - s); ctx.stroke();
  }

  function draw(t) {
    const storm = inStorm(t), night = daylight(t) < 0.05;
    ctx.drawImage(bg[storm ? "storm_background" : night ? "night_background" : "background"], 0, 0);
    // towers by inspection
    const tcols = [S.tower_ok, S.tower_due, S.tower_overdue], ts = S.tower_size;
    W.towers.forEach((tw, j) => {
      let k = 0;
      if (E.knownInspections) {
        const ins = E.inspections[j], n = countUpTo(ins, t), last = n ? ins[n - 1] : -Infinity, wait = t - last;
        k = wait >= W.interval * (1 + S.overdue_after) ? 2 : wait >= W.interval ? 1 : 0;
      }
      ctx.fillStyle = rgb(tcols[k]);
      ctx.fillRect(Math.round(px(tw[0])) - ts, Math.round(py(tw[1])) - ts, 2 * ts + 1, 2 * ts + 1);
    });
    for (const f of E.faults) if (f[0] <= t && t < f[1]) {
      const c = px(f[2]), r = py(f[3]);
      circle(c, r, 7, S.emf, 2); ctx.fillStyle = rgb(S.emf); ctx.font = "10px sans-serif"; ctx.fillText("E", c - 3, r + 4);
    }
    for (let i = countUpTo(strikeT, t - S.strike_flash); i < countUpTo(strikeT, t); i++) {
      const e = E.strikes[i], c = px(e[1]), r = py(e[2]);
      circle(c, r, len(W.danger), S.strike, 2); circle(c, r, 9, S.strike, -1); circle(c, r, 4, S.strike_core, -1);
    }
    for (let i = countUpTo(attackT, t - S.attack_flash); i < countUpTo(attackT, t); i++) {
      const e = E.attacks[i]; circle(px(e[1]), py(e[2]), 10, S.attack, 1);
    }
    for (let i = countUpTo(deathT, t - S.death_flash); i < countUpTo(deathT, t); i++) {
      const e = E.deaths[i]; if (e[1] >= 0) cross(px(e[1]), py(e[2]), S.death, 4, 2);
    }
    const k = sampleAt(t), a = starts[k], b = starts[k + 1];
    // adversaries
    for (let i = a; i < b; i++) if (C.kind[i] > 0) {
      const name = W.adversaryKinds[C.kind[i] - 1] || "", c = qx(i), r = qy(i);
      circle(c, r, len(W.adversarySensor[name] || 0), S.adversary_sensor, 1);
      circle(c, r, S.adversary_radius, S.adversary[name] || S.adversary_other, -1);
    }
    // swarms: sensor circle at the centre, average charge beside the cluster
    const sw = new Map();
    let nBots = 0, lone = 0, dormant = 0;
    for (let i = a; i < b; i++) if (C.kind[i] === 0) {
      nBots++;
      if (C.flags[i] & 8) dormant++;
      if (C.swarm[i] < 0) { lone++; continue; }
      let g = sw.get(C.swarm[i]);
      if (!g) { g = { sx: 0, sy: 0, n: 0, q: 0, right: -1 }; sw.set(C.swarm[i], g); }
      const c = qx(i); g.sx += c; g.sy += qy(i); g.n++; g.q += C.charge[i] === 255 ? 0 : C.charge[i] / 250; g.right = Math.max(g.right, c);
    }
    const labels = nBots <= S.max_labels;
    ctx.font = "10px sans-serif";
    for (const [s, g] of sw) {
      circle(g.sx / g.n, g.sy / g.n, len(W.sensor), S.sensor, 1);
      if (labels) { ctx.fillStyle = rgb(palette(s)); ctx.fillText((g.q / g.n).toFixed(2), g.right + 7, g.sy / g.n + 4); }
    }
    for (let i = a; i < b; i++) if (C.kind[i] === 0) {
      const c = qx(i), r = qy(i), f = C.flags[i], sup = f & 3;
      if (f & 8) { circle(c, r, S.bot_radius, S.dormant, 1); cross(c, r, S.dormant, 3, 2); }
      else if (C.swarm[i] < 0) {
        symbol(c, r, sup, S.lone, false);
        if (labels && C.charge[i] !== 255) { ctx.fillStyle = rgb(S.lone); ctx.fillText((C.charge[i] / 250).toFixed(2), c + 6, r - 4); }
      } else {
        symbol(c, r, sup, palette(C.swarm[i]), true);
        if (f & 4) circle(c, r, 7, S.leader_ring, 1);
      }
      if (i === state.hover) circle(c, r, 10, [0, 0, 0], 2);
    }
    // the track of one swarm, up to t
    if (state.track >= 0) {
      const tr = trackOf(state.track);
      ctx.strokeStyle = rgb(S.track); ctx.lineWidth = 2; ctx.beginPath();
      let pen = false;
      for (let j = 0; j <= k; j++) {
        const p = tr[j];
        if (!p) { pen = false; continue; }
        if (pen) ctx.lineTo(p[1], p[2]); else { ctx.moveTo(p[1], p[2]); pen = true; }
      }
      ctx.stroke();
    }
    // panel
    const e = countUpTo(epT, t), rew = e ? E.episodes[e - 1][1] : 0, steps = e ? E.episodes[e - 1][2] : 0;
    const lines = [
      [`t = ${t.toFixed(1)} s` + (W.duration ? ` / ${W.duration} s` : ""), 17],
      [`${W.name} seed ${W.seed} ${W.method}`, 12],
      [storm ? "storm" : night ? "night" : "day", 13],
      [`swarms ${sw.size}   bots alive ${nBots}`, 13],
      [`lone ${lone}   shut down ${dormant}`, 13],
      [`reward so far ${rew.toFixed(1)}` + (steps ? ` (${(rew / steps).toFixed(3)}/step)` : ""), 13],
      [`strikes ${countUpTo(strikeT, t)}  inspections ${countUpTo(E.inspectedInRun, t)}  lost ${countUpTo(deathT, t)}`, 12],
    ];
    if (D.status !== "complete") lines.push([`run ${D.status}`, 13]);
    let y = 28;
    ctx.fillStyle = rgb(S.text);
    for (const [text, size] of lines) { ctx.font = `${size}px sans-serif`; ctx.fillText(text, V.map + 14, y); y += size > 13 ? 30 : 22; }
    clock.textContent = `t = ${t.toFixed(1)} s`;
    state.frames++;
    state.drawnT = t; state.drawnSample = k;
  }

  function describe(i) {
    const f = C.flags[i], s = C.swarm[i], st = C.state[i], ac = C.action[i];
    const q = C.charge[i] === 255 ? null : C.charge[i] / 250;
    readout.dataset.bot = C.id[i]; readout.dataset.swarm = s; readout.dataset.state = st;
    readout.dataset.action = ac; readout.dataset.charge = q === null ? "" : q.toFixed(4);
    readout.dataset.t = times[sampleAt(state.t)];
    readout.textContent = `bot ${C.id[i]} · ` + (s >= 0 ? `swarm ${s}` + (f & 4 ? " (leader)" : "") : "lone") +
      ` · state ${st >= 0 ? st : "?"} · action ${ac >= 0 ? ac + " " + (D.actions[ac] || "") : "?"}` +
      ` · charge ${q === null ? "?" : q.toFixed(2)} · ${SUPPORT[f & 3]}` + (f & 8 ? " · shut down" : "") +
      ` · t ${times[sampleAt(state.t)].toFixed(1)} s`;
  }
  function nearestBot(mx, my) {
    const k = sampleAt(state.t);
    let best = -1, bd = 100;  // within 10 px
    for (let i = starts[k]; i < starts[k + 1]; i++) if (C.kind[i] === 0) {
      const d = (qx(i) - mx) ** 2 + (qy(i) - my) ** 2;
      if (d < bd) { bd = d; best = i; }
    }
    return best;
  }
  function mouse(ev) {
    const r = canvas.getBoundingClientRect();
    return [(ev.clientX - r.left) * canvas.width / r.width, (ev.clientY - r.top) * canvas.height / r.height];
  }
  canvas.addEventListener("mousemove", (ev) => {
    const i = nearestBot(...mouse(ev));
    if (i !== state.hover) { state.hover = i; if (i >= 0) describe(i); draw(state.t); }
  });
  canvas.addEventListener("click", (ev) => {
    const i = nearestBot(...mouse(ev));
    if (i < 0) return;
    describe(i);
    if (C.swarm[i] >= 0) { state.track = C.swarm[i]; trackSel.value = String(C.swarm[i]); draw(state.t); }
  });
  trackSel.addEventListener("change", () => { state.track = Number(trackSel.value); draw(state.t); });
  // The starting speed is the one asked for (`--speed`), added to the list if it is not on it.
  if (![...speedSel.options].some((o) => Number(o.value) === D.speed)) speedSel.add(new Option(`${D.speed}x`, String(D.speed)));
  speedSel.value = [...speedSel.options].find((o) => Number(o.value) === D.speed).value;
  speedSel.addEventListener("change", () => { state.speed = Number(speedSel.value); });
  slider.addEventListener("input", () => { seek(Number(slider.value)); });
  playBtn.addEventListener("click", () => {
    if (!state.playing && state.t >= D.stop) seek(D.start);
    state.playing = !state.playing; playBtn.textContent = state.playing ? "pause" : "play"; last = null;
  });
  function seek(t) {
    state.t = Math.min(Math.max(t, D.start), D.stop);
    slider.value = String(state.t);
    if (state.hover >= 0) {  // keep reading out the same bot at the new time
      const id = C.id[state.hover], k = sampleAt(state.t);
      state.hover = -1;
      for (let i = starts[k]; i < starts[k + 1]; i++) if (C.kind[i] === 0 && C.id[i] === id) { state.hover = i; describe(i); break; }
    }
    draw(state.t);
  }
  let last = null;
  function tick(now) {
    if (state.playing) {
      if (last !== null) {
        const t = state.t + (now - last) / 1000 * state.speed;
        if (t >= D.stop) { state.playing = false; playBtn.textContent = "play"; }
        seek(t);
      }
      last = now;
    }
    requestAnimationFrame(tick);
  }
  function ready() {
    slider.min = String(D.start); slider.max = String(D.stop); slider.step = "any"; slider.value = String(D.start);
    const notes = [...D.notes];
    if (D.stride > 1) notes.push(`decimated: every ${D.stride}th trajectory sample is shown (page size)`);
    document.getElementById("notes").textContent = notes.join("; ");
    draw(state.t);
    window.replayFirstFrame = performance.now();
    window.replayReady = true;
    requestAnimationFrame(tick);
  }
})();

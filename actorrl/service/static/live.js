// The live fleet page of `actorrl serve`: reads the server-sent events of live/events
// (with the bearer token from the URL fragment #token=... or the form) and draws them.
"use strict";

(() => {
  const STORAGE = "actorrl-live-token";
  const SVG = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);
  let token = null;
  let last = null; // the latest snapshot
  let clockOffset = 0; // server time - this browser's time, seconds
  let retryDelay = 500;

  // -- the token ------------------------------------------------------------------------
  function readToken() {
    const match = location.hash.match(/(?:^#|&)token=([^&]*)/);
    if (match) {
      token = decodeURIComponent(match[1]);
      sessionStorage.setItem(STORAGE, token);
      history.replaceState(null, "", location.pathname + location.search); // out of sight
    } else {
      token = sessionStorage.getItem(STORAGE);
    }
  }

  function askToken(error) {
    token = null;
    sessionStorage.removeItem(STORAGE);
    $("fleet").hidden = true;
    $("login").hidden = false;
    $("login-error").textContent = error || "";
    setState("locked", "locked");
    $("run").textContent = "the fleet's data needs the run's bearer token";
    $("token").focus();
  }

  $("login").addEventListener("submit", (event) => {
    event.preventDefault();
    token = $("token").value.trim();
    if (!token) return;
    sessionStorage.setItem(STORAGE, token);
    $("login").hidden = true;
    connect();
  });

  // -- the stream -----------------------------------------------------------------------
  async function connect() {
    setConnection("connecting…");
    let response;
    try {
      response = await fetch("live/events", {
        headers: { Authorization: "Bearer " + token }, cache: "no-store",
      });
    } catch (error) {
      return retry("cannot reach the coordinator");
    }
    if (response.status === 401 || response.status === 403) {
      const body = await response.json().catch(() => ({}));
      return askToken(body.error || "HTTP " + response.status);
    }
    if (!response.ok) return retry("HTTP " + response.status);
    retryDelay = 500;
    const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read().catch(() => ({ done: true }));
      if (done) break;
      buffer += value;
      let end;
      while ((end = buffer.indexOf("\n\n")) >= 0) {
        handleFrame(buffer.slice(0, end));
        buffer = buffer.slice(end + 2);
      }
    }
    if (last && (last.state === "finished" || last.state === "failed")) {
      setConnection("the run is over: these are its final figures");
    } else {
      retry("the stream ended");
    }
  }

  function retry(reason) {
    setConnection(reason + ": retrying in " + (retryDelay / 1000).toFixed(1) + " s");
    setTimeout(connect, retryDelay);
    retryDelay = Math.min(retryDelay * 2, 10000);
  }

  function handleFrame(frame) {
    let kind = "message";
    const data = [];
    for (const line of frame.split("\n")) {
      if (line.startsWith(":")) continue; // a keep-alive comment
      if (line.startsWith("event:")) kind = line.slice(6).trim();
      else if (line.startsWith("data:")) data.push(line.slice(5).replace(/^ /, ""));
    }
    if (kind === "fleet" && data.length) render(JSON.parse(data.join("\n")));
  }

  // -- drawing --------------------------------------------------------------------------
  function render(snap) {
    last = snap;
    clockOffset = snap.server_time - Date.now() / 1000;
    $("login").hidden = true;
    $("fleet").hidden = false;
    const run = snap.run;
    $("run").textContent = `${run.algorithm} · M = ${run.agents} agents · seed ${run.seed}` +
      ` · horizon T = ${num(run.horizon)} · optimal gain ${run.gain.toFixed(4)}`;
    setState(snap.state, snap.state);
    document.body.dataset.state = snap.state;

    $("epoch").textContent = num(snap.epoch);
    $("sync-time").textContent = snap.rounds ? `last sync at t = ${num(snap.sync_time)}` : "no sync yet";
    $("rounds").textContent = num(snap.rounds);
    $("samples").textContent = `${num(snap.samples)} samples pooled`;
    const reached = Math.max(0, ...snap.agents.map((a) => a.time));
    $("time").textContent = num(reached);
    $("time-detail").textContent = `of T = ${num(run.horizon)}`;
    $("time-bar").style.width = `${Math.min(100, (100 * reached) / run.horizon)}%`;

    const rs = snap.round_seconds;
    $("latency").textContent = rs.count ? ms(rs.p50) : "–";
    $("latency-detail").textContent = rs.count
      ? `p95\u00a0${ms(rs.p95)} · last\u00a0${ms(rs.last)}` : "no round yet";

    if (snap.regret_known) {
      $("regret").textContent = num(snap.mean_regret, 1);
      $("regret-detail").textContent = "mean over the agents";
    } else {
      $("regret").textContent = "–";
      $("regret-detail").textContent = "unknown: uploads before a restart were not seen";
    }

    const f = snap.fleet;
    $("agents-count").textContent = `${f.joined} / ${run.agents}`;
    $("agents-detail").textContent =
      `${f.lost} lost · ${f.replaced} replaced\n${f.finished} finished`;

    // simulated time runs from 0 to where the fleet is now (the horizon once it is over)
    const now = snap.state === "finished" ? run.horizon : Math.max(reached, snap.sync_time);
    const xMax = Math.min(run.horizon, niceMax(Math.max(now, 1)));
    drawChart($("chart-rounds"), stairs(snap.series.rounds, now), { xMax, xLabel: "t" });
    drawChart($("chart-regret"), snap.series.regret, { xMax, xLabel: "t" });
    drawChart($("chart-latency"), snap.series.latency.map(([k, s]) => [k, 1000 * s]),
      { xMax: niceMax(Math.max(4, rs.count)), xLabel: "round", dots: true });
    renderAgents(snap);
    tick();
  }

  function renderAgents(snap) {
    const body = $("agents").tBodies[0];
    while (body.rows.length > snap.agents.length) body.deleteRow(-1);
    while (body.rows.length < snap.agents.length) {
      const row = body.insertRow();
      for (let c = 0; c < 7; c++) row.insertCell();
      row.cells[2].className = row.cells[3].className = "num";
      row.cells[5].className = row.cells[6].className = "num";
      const bar = document.createElement("div");
      bar.className = "bar small";
      bar.appendChild(document.createElement("div"));
      const label = document.createElement("span");
      row.cells[4].append(label, bar);
    }
    snap.agents.forEach((a, i) => {
      const row = body.rows[i];
      row.dataset.agent = a.agent;
      row.dataset.status = a.status;
      row.cells[0].textContent = a.agent;
      const badge = document.createElement("span");
      badge.className = `badge ${a.status}`;
      badge.textContent = a.status;
      row.cells[1].replaceChildren(badge);
      row.cells[2].textContent = a.joins;
      row.cells[3].textContent = num(a.steps);
      row.cells[4].firstChild.textContent = num(a.time);
      row.cells[4].lastChild.firstChild.style.width =
        `${Math.min(100, (100 * a.time) / snap.run.horizon)}%`;
      row.cells[5].textContent = a.regret === null ? "–" : num(a.regret, 1);
    });
  }

  function tick() { // the "last contact" ages, between two snapshots too
    if (!last) return;
    const now = Date.now() / 1000 + clockOffset;
    const body = $("agents").tBodies[0];
    last.agents.forEach((a, i) => {
      const cell = body.rows[i] && body.rows[i].cells[6];
      if (cell) cell.textContent = a.last_contact === null ? "never" : ago(now - a.last_contact);
    });
    if (last.state === "running" || last.state === "waiting") {
      setConnection(`live · updated ${ago(now - last.server_time)}`);
    }
  }
  setInterval(tick, 1000);

  function stairs(points, until) { // rounds as a staircase: each sync adds one
    const out = [];
    points.forEach(([t, k], i) => {
      if (i > 0) out.push([t, out[out.length - 1][1]]);
      out.push([t, k]);
    });
    if (out.length && until > out[out.length - 1][0]) out.push([until, out[out.length - 1][1]]);
    return out;
  }

  function drawChart(svg, points, options) {
    const W = 400, H = 190, left = 48, right = 12, top = 10, bottom = 30;
    const xMax = options.xMax || 1;
    const yMax = niceMax(Math.max(1e-9, ...points.map((p) => p[1])));
    const x = (v) => left + ((W - left - right) * v) / xMax;
    const y = (v) => H - bottom - ((H - top - bottom) * v) / yMax;
    svg.replaceChildren();
    for (let i = 0; i <= 4; i++) {
      const v = (yMax * i) / 4;
      svg.appendChild(el("line", { x1: left, x2: W - right, y1: y(v), y2: y(v),
        class: i ? "grid" : "axis" }));
      svg.appendChild(el("text", { x: left - 6, y: y(v) + 4, class: "tick end" }, short(v)));
    }
    for (let i = 0; i <= 4; i++) {
      const v = (xMax * i) / 4;
      svg.appendChild(el("text", { x: x(v), y: H - bottom + 16,
        class: i === 0 ? "tick start" : i === 4 ? "tick end" : "tick middle" }, short(v)));
    }
    svg.appendChild(el("text", { x: W - right, y: H - 2, class: "tick end label" },
      options.xLabel));
    if (!points.length) {
      svg.appendChild(el("text", { x: (left + W - right) / 2, y: (top + H - bottom) / 2,
        class: "empty" }, "no data yet"));
      return;
    }
    const path = points.map((p) => `${x(p[0]).toFixed(1)},${y(p[1]).toFixed(1)}`).join(" ");
    svg.appendChild(el("polyline", { points: path, class: "line" }));
    if (options.dots && points.length <= 120) {
      for (const p of points) svg.appendChild(el("circle", { cx: x(p[0]), cy: y(p[1]), r: 2 }));
    }
  }

  function el(name, attributes, text) {
    const node = document.createElementNS(SVG, name);
    for (const [k, v] of Object.entries(attributes)) node.setAttribute(k, v);
    if (text !== undefined) node.textContent = text;
    return node;
  }

  function niceMax(v) { // the top of an axis of 4 steps of a round size, at least v
    const step = v / 4, p = Math.pow(10, Math.floor(Math.log10(step)));
    for (const m of [1, 1.5, 2, 2.5, 3, 4, 5, 6, 8, 10]) if (m * p >= step) return 4 * m * p;
    return 40 * p;
  }

  function short(v) {
    const a = Math.abs(v);
    if (a >= 1e6) return +(v / 1e6).toFixed(1) + "M";
    if (a >= 1e4) return +(v / 1e3).toFixed(1) + "k";
    return +v.toFixed(a < 10 ? 2 : 0) + "";
  }

  function num(v, digits = 0) {
    return Number(v).toLocaleString("en-US", { minimumFractionDigits: digits,
      maximumFractionDigits: digits });
  }

  function ms(seconds) {
    const v = 1000 * seconds;
    return (v < 10 ? v.toFixed(2) : v < 100 ? v.toFixed(1) : v.toFixed(0)) + "\u00a0ms";
  }

  function ago(seconds) {
    const s = Math.max(0, seconds);
    if (s < 60) return s.toFixed(s < 10 ? 1 : 0) + " s ago";
    if (s < 3600) return (s / 60).toFixed(0) + " min ago";
    return (s / 3600).toFixed(1) + " h ago";
  }

  function setState(label, kind) {
    const pill = $("state");
    pill.textContent = label;
    pill.className = `pill ${kind}`;
  }

  function setConnection(text) { $("connection").textContent = text; }

  window.addEventListener("hashchange", () => { // a token pasted into the address bar
    if (/(?:^#|&)token=/.test(location.hash)) location.reload();
  });
  readToken();
  if (token) connect(); else askToken();
})();

// The page: pick a run, click a start, sub-goals and a target, press Steer, watch the agent go.
// Everything it shows comes from the JSON API (/api/...); the scenario lives in the URL's hash.
"use strict";

const $ = (id) => document.getElementById(id);
const state = {
  runs: [], run: null, info: null, stage: 0,
  start: null, subgoals: [], target: null,
  kd: [],  // key-door: the user's sub-goals of each stage (the start, key and door are the stage's own)
  result: null, oracle: null, path: null, optimal: null, shown: 0, timer: null,
  set: null, setIndex: 0, hashMap: null, hashMapName: null,
  zoom: 1, maps: [], mapName: null,  // the zoom factor; the maps the server lists (serve --maps), the one shown
  layer: null, layerRows: null,      // a big map's walls (or kinds of ground) drawn once, a pixel a cell
  worlds: [],                        // the worlds the server lists (serve --worlds): a terrain run's true costs
  policy: null,                      // a terrain run's policy answer (/api/policy): its moves round a cell
  plays: null,                       // the rollouts of the last Roll out: every play's path, drawn faint
};
const SMALL_CELLS = 64 * 64;  // up to this many cells a map is drawn cell by cell, with grid lines and heat
const MAX_CANVAS = 8192;      // the largest side the zoomed canvas may take, in pixels

let token = sessionStorage.getItem("steerable-token");  // a server bound beyond this machine asks for one

async function api(path, body, retried = false) {
  const headers = body === undefined ? {} : {"Content-Type": "application/json"};
  if (token) headers.Authorization = `Bearer ${token}`;
  const response = await fetch(path, body === undefined ? {headers} : {
    method: "POST", headers, body: JSON.stringify(body),
  });
  if (response.status === 401 && !retried) {  // asked once; the answer is kept for this tab
    const given = window.prompt("This server needs its token (steerable serve --token):");
    if (given) {
      token = given;
      sessionStorage.setItem("steerable-token", given);
      return api(path, body, true);
    }
  }
  let data = {};
  try { data = await response.json(); } catch (err) { data = {}; }
  if (!response.ok) throw new Error(errorMessage(response, data));
  return data;
}

function errorMessage(response, data) {  // one line a person can act on, for each refusal the server states
  const why = data.error || response.statusText;
  switch (response.status) {
    case 401: return `Not allowed (401): ${why}. Reload the page to give the token again.`;
    case 413: return `Too large for this server (413): ${why}.`;
    case 422: return `Not steered (422): ${why}.`;
    case 503: {
      const wait = response.headers.get("Retry-After");
      return `The server is busy (503): ${why}.${wait ? ` Try again in ${wait} s.` : ""}`;
    }
    default: return why;
  }
}

function showError(message) { $("error").textContent = message || ""; }

// --- drawing
function cellSize() {  // pixels a cell: whole ones where a cell fits 600 px at least once, at the zoom chosen
  const info = state.info;
  const fit = Math.min(600 / info.width, 600 / info.height);
  return (fit >= 1 ? Math.floor(fit) : fit) * state.zoom;
}

function cellColour(rows, x, y) {  // [r, g, b]: a terrain run's kind of ground, else white free and dark walls
  const colours = state.info.colours;
  if (colours && rows === state.info.map) return colours[y][x];
  const shade = rows[y][x] === "#" ? 0x33 : 0xff;
  return [shade, shade, shade];
}

function wallLayer(rows) {  // a canvas a pixel a cell, each cell's colour: drawn scaled, without smoothing
  if (state.layerRows === rows) return state.layer;
  const layer = document.createElement("canvas");
  layer.width = rows[0].length;
  layer.height = rows.length;
  const ctx = layer.getContext("2d");
  const image = ctx.createImageData(layer.width, layer.height);
  for (let y = 0; y < layer.height; y++) {
    for (let x = 0; x < layer.width; x++) {
      const [r, g, b] = cellColour(rows, x, y), at = 4 * (y * layer.width + x);
      image.data[at] = r;
      image.data[at + 1] = g;
      image.data[at + 2] = b;
      image.data[at + 3] = 255;
    }
  }
  ctx.putImageData(image, 0, 0);
  state.layer = layer;
  state.layerRows = rows;
  return layer;
}

function stageRows() {
  const info = state.info;
  return info.task === "keydoor" ? info.stages[state.stage].rows : info.map;
}

function draw() {
  const canvas = $("map"), ctx = canvas.getContext("2d");
  const info = state.info;
  if (!info) return;
  const size = cellSize();
  canvas.width = Math.ceil(info.width * size);
  canvas.height = Math.ceil(info.height * size);
  $("zoom-at").textContent = `${Math.round(state.zoom * 100)}%`;
  const rows = stageRows();
  // a run that never walked the map it steers on (a maps or terrain run) has no visit counts: no heat
  const visits = !info.visits ? null : info.task === "keydoor" ? info.visits[state.stage] : info.visits;
  let most = 1;
  const small = info.width * info.height <= SMALL_CELLS;
  if (small && visits && $("heat").checked) for (const row of visits) for (const v of row) most = Math.max(most, v);
  if (!small) {
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(wallLayer(rows), 0, 0, info.width * size, info.height * size);
  }
  for (let y = 0; small && y < info.height; y++) {
    for (let x = 0; x < info.width; x++) {
      const wall = rows[y][x] === "#";
      let fill = `rgb(${cellColour(rows, x, y).join(", ")})`;
      if (!wall && visits && $("heat").checked && !info.colours) {  // a terrain run visited nothing: its ground shows
        const share = Math.log1p(visits[y][x]) / Math.log1p(most);
        fill = `rgba(255, 140, 0, ${share.toFixed(3)})`;
        ctx.fillStyle = "#fff";
        ctx.fillRect(x * size, y * size, size, size);
      }
      ctx.fillStyle = fill;
      ctx.fillRect(x * size, y * size, size, size);
      ctx.strokeStyle = "#ddd";
      ctx.strokeRect(x * size, y * size, size, size);
    }
  }
  if (info.task === "keydoor") {
    const stage = info.stages[state.stage];
    mark(stage.key, "#d4a017", "K");
    mark(stage.door, "#7a4b1f", "D");
    mark(stage.penalty, "#c0392b", "P");
  }
  if (state.plays) {  // every play faint, where they agree the line darkens; a play that met a hazard ends in a cross
    for (const play of state.plays) {
      line(play.path, play.success ? "rgba(44, 154, 44, 0.22)" : "rgba(198, 40, 40, 0.3)", Math.max(1.5, size * 0.18));
      if (!play.success) cross(play.path[play.path.length - 1]);
    }
  }
  if (state.policy && $("arrows").checked) arrows(state.policy);
  if (state.optimal && $("show-optimal").checked) line(state.optimal, "rgba(0, 120, 255, 0.45)", Math.max(3, size * 0.45));
  if (state.path) line(state.path.slice(0, state.shown + 1), "#2c9a2c", Math.max(1.5, size * 0.22));
  if (state.path && state.shown < state.path.length) {
    const [ax, ay] = state.path[state.shown];
    ctx.fillStyle = "#2c9a2c";
    ctx.beginPath();
    ctx.arc((ax + 0.5) * size, (ay + 0.5) * size, Math.max(3, size * 0.35), 0, 2 * Math.PI);
    ctx.fill();
  }
  if (info.task === "keydoor") {
    mark(info.stages[state.stage].start, "#1565c0", "S");
    (state.kd[state.stage] || []).forEach((p, i) => mark(p, "#8e44ad", String(i + 1)));
  } else {
    if (state.start) mark(state.start, "#1565c0", "S");
    state.subgoals.forEach((p, i) => mark(p, "#8e44ad", String(i + 1)));
    if (state.target) mark(state.target, "#c62828", "T");
  }

  function mark([x, y], color, text) {
    ctx.fillStyle = color;
    if (size < 8) {  // a cell too small for a letter: a dot that stays visible
      ctx.beginPath();
      ctx.arc((x + 0.5) * size, (y + 0.5) * size, 5, 0, 2 * Math.PI);
      ctx.fill();
      return;
    }
    ctx.fillRect(x * size + 2, y * size + 2, size - 4, size - 4);
    ctx.fillStyle = "#fff";
    ctx.font = `bold ${Math.floor(size * 0.55)}px sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillText(text, (x + 0.5) * size, (y + 0.5) * size);
  }
  function cross([x, y]) {
    ctx.strokeStyle = "rgba(198, 40, 40, 0.8)";
    ctx.lineWidth = Math.max(1.5, size * 0.12);
    const r = Math.max(3, size * 0.3), cx = (x + 0.5) * size, cy = (y + 0.5) * size;
    ctx.beginPath();
    ctx.moveTo(cx - r, cy - r); ctx.lineTo(cx + r, cy + r);
    ctx.moveTo(cx + r, cy - r); ctx.lineTo(cx - r, cy + r);
    ctx.stroke();
    ctx.lineWidth = 1;
  }
  function arrows(policy) {  // the move from every cell it answered; the cell asked about in orange, larger
    const asked = policy.from;
    policy.rows.forEach((row, j) => {
      for (let i = 0; i < row.length; i++) {
        if (row[i] === ".") continue;
        const x = policy.x0 + i, y = policy.y0 + j, isAsked = x === asked[0] && y === asked[1];
        if (size < 6 && !isAsked) continue;  // too small to read: the asked cell's alone
        arrow(x, y, policy.moves[Number(row[i])], isAsked);
      }
    });
  }
  function arrow(x, y, [dx, dy], big) {
    const norm = Math.hypot(dx, dy), reach = size * (big ? 0.6 : 0.36);
    const cx = (x + 0.5) * size, cy = (y + 0.5) * size, ux = dx / norm, uy = dy / norm;
    const tx = cx + ux * reach, ty = cy + uy * reach, head = Math.max(2.5, size * (big ? 0.3 : 0.18));
    ctx.strokeStyle = ctx.fillStyle = big ? "#e67e22" : "rgba(40, 40, 40, 0.7)";
    ctx.lineWidth = big ? Math.max(2, size * 0.12) : Math.max(1, size * 0.06);
    ctx.beginPath();
    ctx.moveTo(cx - ux * reach * 0.6, cy - uy * reach * 0.6);
    ctx.lineTo(tx, ty);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(tx + ux * head, ty + uy * head);
    ctx.lineTo(tx - uy * head * 0.7, ty + ux * head * 0.7);
    ctx.lineTo(tx + uy * head * 0.7, ty - ux * head * 0.7);
    ctx.fill();
    ctx.lineWidth = 1;
  }
  function line(points, color, width) {
    if (points.length < 2) return;
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.lineJoin = "round";
    ctx.beginPath();
    points.forEach(([x, y], i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, (x + 0.5) * size, (y + 0.5) * size));
    ctx.stroke();
    ctx.lineWidth = 1;
  }
}

// --- the scenario and its list
function currentSubgoals() {
  return state.info && state.info.task === "keydoor" ? state.kd[state.stage] : state.subgoals;
}

function renderPoints() {
  const keydoor = state.info && state.info.task === "keydoor";
  const stage = keydoor ? state.info.stages[state.stage] : null;
  $("start-at").textContent = keydoor ? `${stage.start.join(",")} (stage ${state.stage + 1})` : (state.start ? state.start.join(",") : "-");
  $("target-at").textContent = keydoor ? `key ${stage.key.join(",")}, then door ${stage.door.join(",")}` : (state.target ? state.target.join(",") : "-");
  const list = $("subgoals");
  list.innerHTML = "";
  const subgoals = currentSubgoals();
  subgoals.forEach((p, i) => {
    const item = document.createElement("li");
    item.textContent = `sub-goal ${p.join(",")}`;
    for (const [label, act] of [["up", -1], ["down", 1], ["remove", 0]]) {
      const button = document.createElement("button");
      button.type = "button";
      button.textContent = label;
      button.dataset.index = String(i);
      button.addEventListener("click", () => {
        if (act === 0) subgoals.splice(i, 1);
        else if (i + act >= 0 && i + act < subgoals.length) {
          [subgoals[i], subgoals[i + act]] = [subgoals[i + act], subgoals[i]];
        }
        changed();
      });
      item.appendChild(button);
    }
    list.appendChild(item);
  });
}

function scenarioFile(forExport = false) {
  if (state.info && state.info.task === "keydoor") {
    return {
      env: "keydoor",
      budget_per_subgoal: Number($("budget").value),
      scenarios: [{name: "page", stages: state.kd.map((subgoals) => ({subgoals}))}],
    };
  }
  const scenario = {name: "page", start: state.start, subgoals: state.subgoals, target: state.target};
  const file = {order: $("order").value, budget_per_subgoal: Number($("budget").value), scenarios: [scenario]};
  // a served map goes by its name (map_name in the request), a terrain run's by the run: their rows never travel
  // in a request body
  const ownMap = state.info && (state.mapName || state.info.task === "terrain");
  if (state.info && state.info.task !== "keydoor" && (!ownMap || forExport)) file.map = state.info.map;
  return file;
}

function changed() {
  state.result = state.oracle = state.path = state.optimal = state.plays = null;
  if (state.policy && !samePoint(state.policy.goal, firstGoal())) state.policy = null;
  if ($("arrows").checked && !state.policy && firstGoal() && state.start) askPolicy(state.start);
  renderPoints();
  writeHash();
  draw();
}

function writeHash() {
  const parts = new URLSearchParams();
  if (state.run) parts.set("run", state.run);
  if (state.start) parts.set("start", state.start.join(","));
  if (state.subgoals.length) parts.set("via", state.subgoals.map((p) => p.join(",")).join(";"));
  if (state.kd.some((s) => s.length)) parts.set("kd", state.kd.map((s) => s.map((p) => p.join(",")).join(";")).join("|"));
  if (state.target) parts.set("target", state.target.join(","));
  if (state.info && state.info.task === "maps" && state.mapName) parts.set("mapname", state.mapName);
  else if (state.info && state.info.task === "maps") parts.set("map", state.info.map.join("/"));
  parts.set("order", $("order").value);
  parts.set("controller", $("controller").value);
  if ($("world").value) parts.set("world", $("world").value);
  parts.set("budget", $("budget").value);
  history.replaceState(null, "", "#" + parts.toString());
}

function readHash() {
  const parts = new URLSearchParams(location.hash.slice(1));
  const pos = (text) => {  // "x,y" of two whole numbers >= 0, else nothing (a hand-edited or stale link)
    const p = text ? text.split(",").map(Number) : [];
    return p.length === 2 && p.every((v) => Number.isInteger(v) && v >= 0) ? p : null;
  };
  state.start = pos(parts.get("start"));
  state.target = pos(parts.get("target"));
  state.subgoals = parts.get("via") ? parts.get("via").split(";").map(pos).filter(Boolean) : [];
  state.kd = parts.get("kd") ? parts.get("kd").split("|").map((s) => (s ? s.split(";").map(pos).filter(Boolean) : [])) : [];
  for (const key of ["order", "controller", "budget"]) if (parts.get(key)) $(key).value = parts.get(key);
  state.hashBudget = parts.get("budget");
  state.hashController = parts.get("controller");
  state.hashMap = parts.get("map") ? parts.get("map").split("/") : null;
  state.hashMapName = parts.get("mapname");
  state.hashWorld = parts.get("world");
  return parts.get("run");
}

// --- a policy over what a terrain run learned its ground does: its moves, and plays with the world's chance
const samePoint = (a, b) => Boolean(a && b && a[0] === b[0] && a[1] === b[1]);
function firstGoal() { return state.subgoals.length ? state.subgoals[0] : state.target; }
const DIRECTIONS = {"0,-1": "up", "0,1": "down", "-1,0": "left", "1,0": "right",
  "-1,-1": "up-left", "1,-1": "up-right", "-1,1": "down-left", "1,1": "down-right"};

async function askPolicy(from) {  // the move from ``from`` towards the first goal, and its neighbours' moves
  const goal = firstGoal();
  if (!goal) { showError("place a target (or a sub-goal) first: the policy moves towards a goal"); return; }
  try {
    const policy = await api("/api/policy", {run: state.run, from, goal});
    state.policy = policy;
    const at = $("policy-at");
    at.dataset.action = policy.action === null ? "" : String(policy.action);
    at.dataset.from = from.join(",");
    const move = policy.action === null ? null : DIRECTIONS[policy.moves[policy.action].join(",")];
    const cost = policy.expected_cost === null ? "" : `, expected cost ${policy.expected_cost.toFixed(2)} to ${goal.join(",")}`;
    at.textContent = samePoint(from, goal) ? `${from.join(",")} is the goal`
      : move ? `from ${from.join(",")} the policy moves ${move}${cost}${policy.sure ? "" : " (no way there is sure)"}`
      : `from ${from.join(",")} the policy has no move: ${goal.join(",")} is not reached from there over what it learned`;
    if (!$("arrows").checked) $("arrows").checked = true;
    draw();
  } catch (err) { showError(err.message); }
}
$("arrows").addEventListener("change", () => {
  if ($("arrows").checked && !state.policy && state.start) askPolicy(state.start);
  else draw();
});

async function rollOut() {  // the scenario played N times with the world's chance, every play drawn faint
  showError("");
  clearInterval(state.timer);
  if (!state.start || !state.target) { showError("place a start and a target first"); return; }
  if (!$("world").value) { showError("choose a world: its chance decides where a move slips"); return; }
  const n = Number($("rollouts").value), seed = Number($("roll-seed").value);
  const body = {
    run: state.run, controller: $("controller").value, world: $("world").value,
    rollouts: n, seed, scenarios: {...scenarioFile(), order: "given"},
  };
  const panel = $("result");
  try {
    const row = (await api("/api/steer", body)).scenarios[0];
    state.path = state.optimal = state.result = null;
    state.plays = row.rollouts;
    describe(panel, row, {controller: body.controller, seed});
    document.body.dataset.steered = "done";
    draw();
  } catch (err) { showError(err.message); }
}
$("roll").addEventListener("click", rollOut);

// --- a map of one's own (a train-maps run steers on any map)
function setMap(rows, {keepBudget = false, name = null} = {}) {
  const info = state.info;
  state.mapName = name;
  $("map-name").textContent = name ? `${name} (${rows[0].length} x ${rows.length})` : "";
  if (!name) $("real-map").value = "";
  if (!info.map || rows.length !== info.map.length || rows[0].length !== info.map[0].length) state.zoom = 1;
  info.map = rows;
  info.height = rows.length;
  info.width = rows[0].length;
  info.visits = info.visits_subgoal = null;  // visits are counted on the map a run trained on
  const free = (p) => p && p[0] >= 0 && p[1] >= 0 && p[0] < info.width && p[1] < info.height && rows[p[1]][p[0]] !== "#";
  if (!free(state.start)) state.start = null;
  if (!free(state.target)) state.target = null;
  state.subgoals = state.subgoals.filter(free);
  // a leg across a big maze can outrun 100 steps: the budget grows with the map (as `steerable steer` does)
  const cells = rows.reduce((n, row) => n + Array.from(row).filter((c) => c !== "#").length, 0);
  if (!keepBudget) $("budget").value = String(Math.max(100, cells));
  changed();
}

function toggleWall(x, y) {
  const row = state.info.map[y];
  const rows = [...state.info.map];
  rows[y] = row.slice(0, x) + (row[x] === "#" ? "." : "#") + row.slice(x + 1);
  setMap(rows);
}

$("generate").addEventListener("click", async () => {
  showError("");
  const query = new URLSearchParams({
    kind: $("gen-kind").value, size: $("gen-size").value, seed: $("gen-seed").value, loops: $("gen-loops").value,
  });
  try { setMap((await api(`/api/maps/generate?${query}`)).map); } catch (err) { showError(err.message); }
});
$("no-walls").addEventListener("click", () => setMap(state.info.map.map((row) => row.replace(/#/g, "."))));

async function loadServedMap(name) {  // a map of `steerable serve --maps DIR`, by name
  const data = await api(`/api/maps/${encodeURIComponent(name)}`);
  setMap(data.map, {name});
  $("real-map").value = name;
}
$("real-map").addEventListener("change", () => {
  showError("");
  if ($("real-map").value) loadServedMap($("real-map").value).catch((e) => showError(e.message));
});

// --- zoom: the canvas grows, and the viewport around it scrolls
function zoomTo(factor) {
  if (!state.info) return;
  const side = Math.max(state.info.width, state.info.height) * cellSize() / state.zoom;
  state.zoom = Math.max(1, Math.min(factor, MAX_CANVAS / side));
  draw();
}
$("zoom-in").addEventListener("click", () => zoomTo(state.zoom * 2));
$("zoom-out").addEventListener("click", () => zoomTo(state.zoom / 2));
$("zoom-fit").addEventListener("click", () => zoomTo(1));

// --- clicks
$("map").addEventListener("click", (event) => {
  if (!state.info) return;
  const size = cellSize();
  const box = $("map").getBoundingClientRect();
  const x = Math.floor((event.clientX - box.left) / size), y = Math.floor((event.clientY - box.top) / size);
  if (x < 0 || y < 0 || x >= state.info.width || y >= state.info.height) return;
  const placing = document.querySelector("input[name=mode]:checked").value;
  if (state.info.task === "maps" && placing === "wall") {
    toggleWall(x, y);
    return;
  }
  if (placing === "ask") {  // the policy's move from the cell clicked: no point placed
    if (stageRows()[y][x] === "#") { showError(`${x},${y} is a wall: the policy moves from free ground`); return; }
    showError("");
    askPolicy([x, y]);
    return;
  }
  if (stageRows()[y][x] === "#") {  // said where the eye is, not dropped without a word
    const mode = state.info.task === "keydoor" ? "subgoal" : document.querySelector("input[name=mode]:checked").value;
    showError(`${x},${y} is a wall: place the ${mode === "subgoal" ? "sub-goal" : mode} on free ground`);
    return;
  }
  showError("");
  if (state.info.task === "keydoor") {  // a user sub-goal of the stage shown
    state.kd[state.stage].push([x, y]);
    changed();
    return;
  }
  const mode = document.querySelector("input[name=mode]:checked").value;
  if (mode === "start") state.start = [x, y];
  else if (mode === "target") state.target = [x, y];
  else state.subgoals.push([x, y]);
  const next = {start: "subgoal", subgoal: "subgoal", target: "target", wall: "wall", ask: "ask"}[mode];
  if (mode === "start") document.querySelector(`input[value=${next}]`).checked = true;
  $("placing").textContent = document.querySelector("input[name=mode]:checked").value;
  changed();
});
for (const radio of document.querySelectorAll("input[name=mode]")) {
  radio.addEventListener("change", () => { $("placing").textContent = radio.value; });
}
$("clear").addEventListener("click", () => { state.start = state.target = null; state.subgoals = []; changed(); });
for (const id of ["order", "controller", "budget", "world"]) $(id).addEventListener("change", changed);
$("heat").addEventListener("change", draw);
$("show-optimal").addEventListener("change", draw);
$("speed").addEventListener("input", () => { $("speed-at").textContent = $("speed").value; });
$("stage").addEventListener("change", () => {
  state.stage = Number($("stage").value);
  if (state.result) { state.path = flatPath(state.result); state.optimal = flatPath(state.oracle); state.shown = state.path.length - 1; }
  renderPoints();
  draw();
});

// --- steering
async function steer() {
  showError("");
  clearInterval(state.timer);
  const body = {run: state.run, controller: $("controller").value, order: $("order").value};
  if (state.mapName && state.info.task === "maps") body.map_name = state.mapName;
  if (state.info.task === "keydoor") delete body.order;  // key-door goes through each stage in the given order
  else if (!state.start || !state.target) { showError("place a start and a target first"); return; }
  const terrain = state.info.task === "terrain";
  if (terrain && $("world").value) body.world = $("world").value;
  // the optimum moves as the run does (an 8-move run's is diagonal); a terrain run's is over a world's true
  // costs, so without a world there is none to draw
  const file = scenarioFile();
  const oracleBody = {...body, controller: "oracle", moves: state.info.moves || 4, scenarios: file};
  if (body.controller === "oracle") body.moves = oracleBody.moves;
  try {
    const [report, oracle] = await Promise.all([
      api("/api/steer", {...body, scenarios: file}),
      terrain && !body.world ? null : api("/api/steer", oracleBody),
    ]);
    show(report.scenarios[0], oracle ? oracle.scenarios[0] : null);
  } catch (err) {
    showError(err.message);
  }
}
$("steer").addEventListener("click", steer);

function flatPath(result) {
  if (result && result.stages) {  // key-door: the stage the page shows
    return result.stages[state.stage] ? result.stages[state.stage].path : [];
  }
  return result ? result.path : null;
}

// The result panel: one row of the one result type (docs/protocol.md), walked once or played many times
// (rollouts), in the words and numbers of `steerable evaluate`'s table.
function describe(panel, row, {controller, seed = null}) {
  const fmt = (v) => (v === null || v === undefined ? "-" : v.toFixed(2));
  if (row.rollouts) {
    const arrived = row.rollouts.filter((r) => r.success).length;
    panel.className = row.success_share === 1 ? "ok" : "failed";
    panel.dataset.rollouts = String(row.rollouts.length);
    panel.dataset.successShare = String(row.success_share);
    panel.dataset.hazardShare = String(row.hazard_share);
    panel.dataset.meanCost = row.mean_cost === null ? "" : row.mean_cost.toFixed(4);
    panel.dataset.optimalExpected = row.optimal_expected_cost === null ? "" : row.optimal_expected_cost.toFixed(4);
    panel.textContent = [
      `${arrived} of ${row.rollouts.length} plays arrived (${Math.round(100 * row.hazard_share)}% met a hazard), seed ${seed}`,
      `mean cost ${fmt(row.mean_cost)} (sd ${fmt(row.cost_std)}); optimal expected ${fmt(row.optimal_expected_cost)}` +
        (row.cost_ratio === null ? "" : `, ratio ${row.cost_ratio.toFixed(3)}`),
      {oracle: "the optimal policy over the world's truth",
        expected: "the policy over what it learned (cost, slip, hazard, one way), acting from wherever it lands",
        costs: "A* over the costs it learned, planned again after every slip"}[controller] || controller,
    ].join("\n");
    return;
  }
  const unvisited = [];
  const goals = row.goals_given || [];
  (row.subgoals_visited_in_training || []).forEach((seen, i) => { if (!seen) unvisited.push(goals[i]); });
  const ratio = row.optimal_ratio === null || row.optimal_ratio === undefined ? "-" : row.optimal_ratio.toFixed(2);
  panel.className = row.success ? "ok" : "failed";
  panel.dataset.steps = String(row.steps);
  panel.dataset.success = String(row.success);
  const costs = typeof row.cost === "number" && typeof row.optimal_cost === "number";
  panel.dataset.cost = costs ? row.cost.toFixed(4) : "";
  panel.dataset.optimalCost = costs ? row.optimal_cost.toFixed(4) : "";
  const world = state.info.task === "terrain" ? $("world").value : "";
  panel.textContent = [
    row.success ? "success" : "FAILED",
    `sub-goals reached: ${row.subgoals_reached}/${row.subgoals_total}`,
    costs
      ? `cost: ${row.cost.toFixed(2)} (optimal ${row.optimal_cost.toFixed(2)}, ratio ${ratio}), ${row.steps} steps`
      : row.optimal_steps === null || row.optimal_steps === undefined
      ? `steps: ${row.steps}`
      : `steps: ${row.steps} (optimal ${row.optimal_steps}, ratio ${ratio})`,
    state.info.task === "terrain"
      ? `${controller === "expected" ? "the policy over what it learned, played without chance (Roll out plays the world's)" : "A* over the costs it learned"}` +
        (world ? `; cost and optimum over the true costs of world ${world}` : ": choose a world to measure the path's true cost")
      : state.info.task === "maps"
      ? "on a map this run never trained on"
      : `sub-goals in cells never visited in training: ${unvisited.length ? unvisited.map((p) => p.join(",")).join(" ") : "none"}`,
  ].join("\n");
}

function show(result, oracle) {
  state.result = result;
  state.oracle = oracle;
  state.path = flatPath(result);
  state.optimal = flatPath(oracle);
  state.shown = 0;
  const panel = $("result");
  panel.className = "";
  panel.textContent = "steering...";
  const finish = () => {
    describe(panel, result, {controller: $("controller").value});
    document.body.dataset.steered = "done";
  };
  document.body.dataset.steered = "running";
  const stride = Math.max(1, Math.ceil(state.path.length / 300));  // a path of thousands of steps plays in seconds
  state.timer = setInterval(() => {
    if (state.shown >= state.path.length - 1) { clearInterval(state.timer); draw(); finish(); return; }
    state.shown = Math.min(state.path.length - 1, state.shown + stride);
    draw();
  }, 1000 / Number($("speed").value));
  draw();
}

// --- scenario sets, import and export
async function loadSet(name) {
  if (!name) return;
  state.set = await api(`/api/scenarios/${encodeURIComponent(name)}`);
  state.setIndex = 0;
  pickScenario();
}

function pickScenario() {
  const set = state.set;
  if (!set || !set.scenarios.length) return;
  const s = set.scenarios[state.setIndex];
  $("which").textContent = `${state.setIndex + 1}/${set.scenarios.length}: ${s.name}`;
  const keydoor = state.info && state.info.task === "keydoor";
  if ((set.env === "keydoor") !== keydoor) { showError(`a ${set.env || "grid"} scenario set, but the run is ${state.info.task}`); return; }
  if (keydoor) state.kd = s.stages.map((st) => (st.subgoals || []).map((p) => [...p]));
  else {
    // a train-maps run steers on the set's own map (without one, the default 20 x 20 grid)
    if (state.info.task === "maps") setMap(set.map || Array.from({length: 20}, () => ".".repeat(20)));
    state.start = s.start; state.target = s.target; state.subgoals = s.subgoals || [];
  }
  if (set.order) $("order").value = set.order;
  if (set.budget_per_subgoal) $("budget").value = set.budget_per_subgoal;
  changed();
}
$("sets").addEventListener("change", () => loadSet($("sets").value).catch((e) => showError(e.message)));
$("prev").addEventListener("click", () => { if (state.set) { state.setIndex = Math.max(0, state.setIndex - 1); pickScenario(); } });
$("next").addEventListener("click", () => {
  if (state.set) { state.setIndex = Math.min(state.set.scenarios.length - 1, state.setIndex + 1); pickScenario(); }
});
$("import").addEventListener("change", async () => {
  const file = $("import").files[0];
  if (!file) return;
  try {
    state.set = JSON.parse(await file.text());
    if (!Array.isArray(state.set.scenarios)) throw new Error("not a scenario file (no 'scenarios' list)");
    state.setIndex = 0;
    pickScenario();
  } catch (err) { showError(`${file.name}: ${err.message}`); }
});
$("export").addEventListener("click", () => {
  const blob = new Blob([JSON.stringify(scenarioFile(true), null, 2)], {type: "application/json"});
  const link = document.createElement("a");
  link.href = URL.createObjectURL(blob);
  link.download = "scenario.json";
  link.click();
});

// --- runs
async function pickRun(id) {
  state.run = id;
  state.info = await api(`/api/runs/${id.split("/").map(encodeURIComponent).join("/")}`);
  state.stage = 0;
  const keydoor = state.info.task === "keydoor";
  $("stage-pick").hidden = !keydoor;
  const anyMap = state.info.task === "maps";
  $("map-tools").hidden = $("wall-mode").hidden = !anyMap;
  $("real-maps").hidden = !anyMap || !state.maps.length;
  $("world-pick").hidden = state.info.task !== "terrain" || !state.worlds.length;
  const hasPolicy = (state.info.controllers || []).includes("expected");
  $("policy-tools").hidden = $("ask-mode").hidden = !hasPolicy;
  state.policy = null;
  if (!hasPolicy) $("arrows").checked = false;
  if (!hasPolicy && document.querySelector("input[name=mode]:checked").value === "ask") {
    document.querySelector("input[name=mode][value=start]").checked = true;
  }
  if ($("world-pick").hidden) $("world").value = "";
  const offered = state.info.controllers || ["subgoal", "policy"];  // the run's own, its default first
  for (const option of $("controller").options) option.hidden = option.value !== "oracle" && !offered.includes(option.value);
  // each run opens on its own default, unless the link names one of its controllers
  const linked = state.hashController && offered.includes(state.hashController);
  $("controller").value = linked ? state.hashController : offered[0];
  state.hashController = null;
  if (!anyMap && document.querySelector("input[name=mode]:checked").value === "wall") {
    document.querySelector("input[name=mode][value=start]").checked = true;
  }
  $("stage").innerHTML = keydoor ? state.info.stages.map((_, i) => `<option value="${i}">${i + 1}</option>`).join("") : "";
  $("hint").textContent = keydoor
    ? "Click the stage shown to add its sub-goals; each stage then takes its key and its door."
    : state.info.task === "terrain"
    ? "Each kind of ground in its colour: place the start, sub-goals and target; choose a world to see the cost."
    : anyMap
      ? "Generate a map or paint walls (Place: wall), then place the start, sub-goals and target: this run never saw it."
      : "Click the map to place the start, then sub-goals, then (with target picked) the target.";
  if (keydoor && state.kd.length !== state.info.stages.length) state.kd = state.info.stages.map(() => []);
  if (state.info.task === "terrain" && !state.hashBudget) {  // a leg across a big map outruns 100 steps
    const cells = state.info.map.reduce((n, row) => n + Array.from(row).filter((c) => c !== "#").length, 0);
    $("budget").value = String(Math.max(100, cells));
  }
  state.hashBudget = null;  // the link's budget holds for the run it names, not the next one picked
  changed();
}
$("run").addEventListener("change", () => pickRun($("run").value).catch((e) => showError(e.message)));

async function boot() {
  const wanted = readHash();
  state.runs = await api("/api/runs");
  const option = (value, text) => { const o = document.createElement("option"); o.value = value; o.textContent = text; return o; };
  $("run").replaceChildren(...state.runs.map((r) => option(r.id, `${r.id} (${r.task || r.error})`)));
  state.maps = (await api("/api/maps")).filter((m) => !m.error);
  $("real-map").replaceChildren(option("", "-"), ...state.maps.map((m) => option(m.name, `${m.name} (${m.width} x ${m.height})`)));
  state.worlds = (await api("/api/worlds")).filter((w) => !w.error);
  $("world").replaceChildren(option("", "-"), ...state.worlds.map((w) => option(w.name, w.name)));
  if (state.worlds.some((w) => w.name === state.hashWorld)) $("world").value = state.hashWorld;
  const sets = await api("/api/scenarios");
  $("sets").replaceChildren(option("", "-"), ...sets.map((s) => option(s.name, `${s.name} (${s.env})`)));
  const first = state.runs.find((r) => r.id === wanted) || state.runs.find((r) => !r.error);
  if (first) {
    const keep = {start: state.start, subgoals: state.subgoals, target: state.target, kd: state.kd};
    $("run").value = first.id;
    await pickRun(first.id);
    Object.assign(state, keep);
    const rows = state.hashMap;
    const fits = rows && rows.length >= 1 && rows.length <= 64 && rows[0].length <= 64;  // as the server steers
    if (state.info.task === "maps" && state.maps.some((m) => m.name === state.hashMapName)) {
      await loadServedMap(state.hashMapName);
      Object.assign(state, keep);
    } else if (state.info.task === "maps" && fits && rows.every((r) => r.length === rows[0].length && /^[.#SG]+$/.test(r))) {
      setMap(rows, {keepBudget: true});
    }
    if (state.info.task === "keydoor" && state.kd.length !== state.info.stages.length) {
      state.kd = state.info.stages.map(() => []);
    }
    changed();
  }
  document.body.dataset.ready = "yes";
}
boot().catch((err) => showError(err.message));

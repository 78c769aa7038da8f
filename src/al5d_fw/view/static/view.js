// The view page: draws what the server computed (joint positions in mm, angles, states);
// live from the event stream /events, or a trace's frames fetched by window (/api/frames).
"use strict";

const SVG_NS = "http://www.w3.org/2000/svg";
const CYCLES_PER_MS = 100000;
const CYCLES_PER_S = 100000000;
const PACKET_ROWS = 30;
const WINDOW_CYCLES = 10 * CYCLES_PER_S;
const JOINTS = ["q0 base", "q1 shoulder", "q2 elbow", "q3 wrist", "q4 wrist rot.", "q5 grip"];

const $ = (id) => document.getElementById(id);
let isLive = false;

function svg(parent, tag, attributes) {
  const element = document.createElementNS(SVG_NS, tag);
  for (const [name, value] of Object.entries(attributes || {})) {
    element.setAttribute(name, value);
  }
  parent.appendChild(element);
  return element;
}

// ------------------------------------------------------------------ the drawing

// A panel maps two coordinates of a point [x, y, z, r] (mm) to SVG units (1 unit = 1 mm).
function makePanel(root, caption, left, horizontal, vertical, uRange, vRange) {
  const [u0, u1] = uRange;
  const [v0, v1] = vRange;
  const top = 50;
  const toX = (u) => left + (u - u0);
  const toY = (v) => top + (v1 - v);
  const clip = svg(svg(root, "defs"), "clipPath", { id: "clip-" + left });
  svg(clip, "rect", { x: left, y: top, width: u1 - u0, height: v1 - v0 });
  const group = svg(root, "g", { "clip-path": `url(#clip-${left})` });
  svg(group, "rect", {
    class: "frame", x: left, y: top, width: u1 - u0, height: v1 - v0,
  });
  for (let u = Math.ceil(u0 / 100) * 100; u <= u1; u += 100) {
    svg(group, "line", { class: u === 0 ? "axis" : "grid", x1: toX(u), x2: toX(u), y1: top, y2: toY(v0) });
    svg(group, "text", { class: "tick", x: toX(u) + 3, y: toY(v0) - 4 }).textContent = String(u);
  }
  for (let v = Math.floor(v0 / 100) * 100 + 100; v <= v1; v += 100) {
    svg(group, "line", { class: v === 0 ? "axis" : "grid", x1: toX(u0), x2: toX(u1), y1: toY(v), y2: toY(v) });
    svg(group, "text", { class: "tick", x: toX(u0) + 3, y: toY(v) - 4 }).textContent = String(v);
  }
  svg(root, "text", { class: "caption", x: left, y: 34 }).textContent = caption;
  const extra = svg(group, "g");
  const link = svg(group, "polyline", { class: "link", points: "" });
  const palm = svg(group, "line", { class: "palm" });
  const jaws = [svg(group, "line", { class: "jaw" }), svg(group, "line", { class: "jaw" })];
  const joints = [];
  for (let i = 0; i < 6; i += 1) {
    joints.push(svg(group, "circle", { class: "joint", r: i === 0 ? 12 : 8 }));
  }
  const at = (p) => [toX(p[horizontal]), toY(p[vertical])];
  return { extra, link, palm, jaws, joints, at, toX, toY };
}

const arm = $("arm");
// side view: r (mm along the arm's plane) across, z up; top view: x across, y up
const side = makePanel(arm, "side view (r-z, mm)", 20, 3, 2, [-320, 480], [-300, 560]);
const topView = makePanel(arm, "top view (x-y, mm)", 840, 0, 1, [-320, 480], [-430, 430]);
svg(side.extra, "line", { class: "table", x1: side.toX(-320), x2: side.toX(480), y1: side.toY(0), y2: side.toY(0) });
svg(topView.extra, "circle", { class: "reach", cx: topView.toX(0), cy: topView.toY(0), r: 449 });

const CHAIN = ["base", "column", "shoulder", "elbow", "wrist", "tip"];

function drawPanel(panel, frame) {
  const points = CHAIN.map((name) => panel.at(frame.points[name]));
  panel.link.setAttribute("points", points.map((p) => p.join(",")).join(" "));
  points.forEach((p, i) => {
    panel.joints[i].setAttribute("cx", p[0]);
    panel.joints[i].setAttribute("cy", p[1]);
  });
  const ends = frame.jaws.map((jaw) => [panel.at(jaw[0]), panel.at(jaw[1])]);
  ends.forEach(([from, to], i) => {
    panel.jaws[i].setAttribute("x1", from[0]);
    panel.jaws[i].setAttribute("y1", from[1]);
    panel.jaws[i].setAttribute("x2", to[0]);
    panel.jaws[i].setAttribute("y2", to[1]);
  });
  panel.palm.setAttribute("x1", ends[0][0][0]);
  panel.palm.setAttribute("y1", ends[0][0][1]);
  panel.palm.setAttribute("x2", ends[1][0][0]);
  panel.palm.setAttribute("y2", ends[1][0][1]);
}

// ------------------------------------------------------------------ the panels

const jointRows = [];
for (let i = 0; i < 6; i += 1) {
  const row = $("joints").tBodies[0].insertRow();
  row.dataset.joint = String(i);
  for (let c = 0; c < 5; c += 1) row.insertCell();
  row.cells[0].textContent = JOINTS[i];
  jointRows.push(row);
}

function hex(mask) {
  return "0x" + mask.toString(16).toUpperCase().padStart(2, "0");
}

function setCell(element, text) {
  if (element.textContent !== text) element.textContent = text;
  return element;
}

function setText(id, text) {
  return setCell($(id), text);
}

function showStatus(frame, cycle) {
  const clock = setText("clock", (cycle / CYCLES_PER_S).toFixed(3) + " s");
  clock.dataset.cycle = String(cycle);
  const led = $("led");
  led.dataset.level = frame.led ? "1" : "0";
  setCell(led.querySelector(".text"), frame.led ? "lit" : "dark");
  const driven = frame.driven.filter(Boolean).length;
  const outputs = setText("outputs", `PCR ${hex(frame.enabled)}: ${driven} of 6 servos driven`);
  outputs.dataset.mask = hex(frame.enabled);
  setText("mode", frame.mode).dataset.mode = frame.mode;
  const p = frame.program;
  let text = "none";
  if (p.commands) {
    text = `${p.commands} commands, ${p.cyclic ? "cyclic" : "once"}${p.paused ? ", paused" : ""}`;
  }
  const program = setText("program", text);
  program.dataset.commands = String(p.commands);
  program.dataset.cyclic = p.cyclic ? "1" : "0";
  program.dataset.paused = p.paused ? "1" : "0";
  let running = p.running === null ? "-" : `${p.running}: ${p.command}`;
  if (p.running === null && p.commands && !isLive) running = "not in the packets (live only)";
  const command = setText("command", running);
  command.dataset.running = p.running === null ? "" : String(p.running);
  setText("resets", String(frame.resets));
  frame.q.forEach((q, i) => {
    const cells = jointRows[i].cells;
    setCell(cells[1], q.toFixed(2) + (i === 5 ? " mm" : "\u00b0"));
    setCell(cells[2], String(frame.drawn[i]));
    setCell(cells[3], (frame.matches[i] / 25).toFixed(2) + " us");
    setCell(cells[4], frame.driven[i] ? "yes" : "no");
  });
}

let shownTasks = "";
function showTasks(tasks) {
  const key = JSON.stringify(tasks);
  if (key === shownTasks) return;
  shownTasks = key;
  $("tasks-note").hidden = tasks !== null;
  const body = $("tasks");
  body.textContent = "";
  for (const [name, number, priority, state, waitsOn] of tasks || []) {
    const row = body.insertRow();
    Object.assign(row.dataset, { task: name, number: String(number), priority: String(priority), state });
    row.dataset.waitsOn = waitsOn || "";
    row.insertCell().textContent = name;
    row.insertCell().textContent = String(priority);
    const badge = document.createElement("span");
    badge.className = "state state-" + state;
    badge.textContent = state;
    row.insertCell().appendChild(badge);
    row.insertCell().textContent = waitsOn || "";
  }
}

let packets = [];
let shownPacketKey = "";
function showPackets(lastSeq) {
  const rows = packets.filter((p) => p.seq <= lastSeq).slice(-PACKET_ROWS).reverse();
  const key = rows.length ? `${rows[0].seq}/${rows.length}` : "";
  if (key === shownPacketKey) return;
  shownPacketKey = key;
  const body = $("packets");
  body.textContent = "";
  for (const p of rows) {
    const row = body.insertRow();
    row.className = "packet";
    Object.assign(row.dataset, {
      seq: String(p.seq), cycle: String(p.cycle), dir: p.dir, name: p.name, text: p.text,
    });
    row.insertCell().textContent = (p.cycle / CYCLES_PER_S).toFixed(3);
    row.insertCell().textContent = p.dir === "rx" ? "host \u2192 board" : "board \u2192 host";
    row.insertCell().textContent = p.name;
    const fields = row.insertCell();
    fields.textContent = p.text;
    fields.title = p.text;
  }
}

// Everything for one frame, shown at virtual time ``cycle``.
function show(frame, cycle) {
  drawPanel(side, frame);
  drawPanel(topView, frame);
  arm.classList.toggle("limp", !frame.driven.some(Boolean));
  const data = arm.dataset;
  frame.q.forEach((q, i) => { data["q" + i] = String(q); });
  data.driven = frame.driven.map((d) => (d ? "1" : "0")).join("");
  data.enabled = hex(frame.enabled);
  data.cycle = String(cycle);
  showStatus(frame, cycle);
  showTasks(frame.tasks);
  showPackets(frame.packet_seq);
}

function connection(state, text) {
  const element = $("connection");
  element.dataset.state = state;
  element.textContent = text;
}

// ------------------------------------------------------------------ live

function live() {
  isLive = true;
  $("source").textContent = "live board";
  const events = new EventSource("events");
  events.onopen = () => connection("live", "live");
  events.onmessage = (message) => {
    const data = JSON.parse(message.data);
    packets = data.packets;
    show(data.frame, data.frame.cycle);
  };
  events.addEventListener("end", () => {
    events.close();
    connection("stopped", "serve stopped");
  });
  events.onerror = () => {
    if (events.readyState !== EventSource.CLOSED) connection("connecting", "reconnecting");
  };
}

// ------------------------------------------------------------------ trace player

function player(info) {
  $("source").textContent = `${info.trace} (${info.scenario})`;
  connection("trace", "trace");
  $("player").hidden = false;
  const seek = $("seek");
  const button = $("play");
  const step = info.frame_cycles;
  seek.min = String(info.start / CYCLES_PER_MS);
  seek.max = String(info.end / CYCLES_PER_MS);
  seek.step = String(step / CYCLES_PER_MS);
  let head = info.start; // virtual time, cycles (not snapped)
  let playing = false;
  let lastWall = 0;
  let buffer = null; // {from, to, frames}
  let loading = null;

  const snap = (cycle) => info.start + Math.floor((cycle - info.start) / step) * step;

  function frameAt(cycle) {
    const frames = buffer.frames;
    let low = 0;
    let high = frames.length - 1;
    while (low < high) {
      const middle = (low + high + 1) >> 1;
      if (frames[middle].cycle <= cycle) low = middle; else high = middle - 1;
    }
    return frames[low];
  }

  function covered(cycle) {
    return buffer !== null && cycle >= buffer.from
      && (cycle < buffer.to - WINDOW_CYCLES / 4 || buffer.to >= info.end);
  }

  async function load(cycle) {
    const from = snap(cycle);
    const response = await fetch(`api/frames?from=${from}&to=${from + WINDOW_CYCLES}`);
    if (!response.ok) throw new Error(`frames: HTTP ${response.status}`);
    const data = await response.json();
    buffer = { from: data.from, to: data.to, frames: data.frames };
    packets = data.packets;
  }

  function display() {
    const cycle = snap(head);
    if (!covered(cycle)) {
      if (loading === null) {
        loading = load(cycle).then(
          () => { loading = null; display(); },
          (error) => { loading = null; connection("error", String(error)); },
        );
      }
      return;
    }
    seek.value = String(cycle / CYCLES_PER_MS);
    show(frameAt(cycle), cycle);
  }

  function setPlaying(on) {
    playing = on;
    button.textContent = on ? "Pause" : "Play";
    button.dataset.playing = on ? "1" : "0";
    lastWall = performance.now();
  }

  button.addEventListener("click", () => {
    if (!playing && head >= info.end) head = info.start;
    setPlaying(!playing);
  });
  seek.addEventListener("input", () => {
    head = Number(seek.value) * CYCLES_PER_MS;
    display();
  });
  document.addEventListener("keydown", (event) => {
    if (event.key === " " && event.target.tagName !== "BUTTON") {
      event.preventDefault();
      button.click();
    }
  });
  setInterval(() => {
    if (!playing) return;
    const now = performance.now();
    const rate = Number($("rate").value);
    head = Math.min(info.end, head + (now - lastWall) * rate * CYCLES_PER_MS);
    lastWall = now;
    if (head >= info.end) setPlaying(false);
    display();
  }, 30);
  display();
}

fetch("api/info")
  .then((response) => response.json())
  .then((info) => (info.kind === "live" ? live() : player(info)))
  .catch((error) => connection("error", String(error)));

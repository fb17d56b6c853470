// The page: shows the live view and state, and sends the stick, the buttons and utterances.
// The robot runs on the server at 10 Hz; this page only sends the latest input every 50 ms, so
// typing, a slow frame or a lost message never blocks it (the server's watchdog holds the robot
// if input stops arriving). The server pings the page and drops it if it does not answer (a
// stalled page must not keep control); the access token of this page's URL opens the socket.
"use strict";

const $ = (id) => document.getElementById(id);
const SEND_MS = 50;
const DEADBAND = 0.12;
const AXIS_NAMES = ["x", "y", "z", "roll", "pitch", "yaw"];

const keys = new Set();
const touch = { active: false, z: [0, 0] };
let ws = null;
let seq = 0;
let role = "watcher";
let gamepadButtons = [];
let frameUrl = null;
let stickAxes = 2; // 6 in the teleop condition: (x, y, z, roll, pitch, yaw) of the hand, base frame
const shown = { task: null, condition: null }; // what the server last said, so a choice in progress is kept

const TOKEN = new URLSearchParams(location.search).get("token") || "";

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  ws = new WebSocket(`${scheme}://${location.host}/ws?token=${encodeURIComponent(TOKEN)}`);
  ws.binaryType = "blob";
  ws.onopen = () => setPill("connection", "connected", true);
  ws.onclose = (event) => {
    setPill("connection", `disconnected${event.reason ? ": " + event.reason : ""}`, false);
    setTimeout(connect, 1000);
  };
  ws.onmessage = (event) => {
    if (event.data instanceof Blob) return showFrame(event.data);
    const message = JSON.parse(event.data);
    if (message.type === "ping") send({ type: "pong", id: message.id });
    else if (message.type === "hello") hello(message);
    else if (message.type === "role") setRole(message.role);
    else if (message.type === "state") showState(message);
    else if (message.type === "reply") showReply(message);
    else if (message.type === "error") showError(message.message);
  };
}

function send(message) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return false;
  ws.send(JSON.stringify(message));
  return true;
}

function setPill(id, text, ok) {
  const pill = $(id);
  pill.textContent = text;
  pill.className = "pill " + (ok === undefined ? "" : ok ? "ok" : "bad");
}

function setRole(value) {
  role = value;
  setPill("role", value === "controller" ? "you control the robot" : "watching", value === "controller");
}

function hello(message) {
  setRole(message.role);
  fill($("task"), message.tasks);
  fill($("condition"), message.conditions);
}

function fill(select, values) {
  select.replaceChildren(...values.map((v) => new Option(v, v)));
}

function showFrame(blob) {
  const url = URL.createObjectURL(blob);
  $("view").src = url;
  if (frameUrl) URL.revokeObjectURL(frameUrl);
  frameUrl = url;
}

function showState(state) {
  window.lilacState = state; // for people poking at the page, and for the browser tests
  stickAxes = state.stick_axes || 2;
  const held = state.lost ? `robot lost: ${state.lost}` : state.fault ? `fault: ${state.fault} (let go of the stick)`
    : !state.ready ? "homing" : state.watchdog ? "holding (no input)" : state.stopped ? "stopped" : "";
  setPill("watchdog", held || "live", !held);
  $("rate").textContent = state.loop && state.loop.period_ms_median ? `tick ${state.loop.period_ms_median} ms` : "";
  for (const name of ["task", "condition"]) {
    if (state[name] !== shown[name]) $(name).value = shown[name] = state[name]; // only when the server's changes
  }
  const items = [];
  if (state.instruction) items.push(`<li><b>instruction:</b> ${escape(state.instruction)}</li>`);
  state.stack.forEach((text, i) => items.push(`<li>${escape(text)} <span class="muted">(as "${escape(state.understood[i])}")</span></li>`));
  $("stack").innerHTML = items.join("") || '<li class="muted">nothing yet: type an instruction</li>';
  $("axes").tBodies[0].innerHTML = state.axes
    .map((axis, i) => `<tr><td class="${i ? "axis-y" : "axis-x"}">${i ? "up/down" : "left/right"}</td>${describeAxis(axis)}</tr>`)
    .join("") || '<tr><td class="muted">no control space (imitation acts alone, or no instruction)</td></tr>';
  $("subtasks").innerHTML = Object.entries(state.subtasks)
    .map(([name, done]) => `<span class="${done ? "done" : ""}">${name}</span>`).join("");
  $("status").textContent = `${state.robot} t ${state.time}s  ee (${(state.ee || []).join(", ")})  gripper ${state.gripper_opening}` +
    (Object.keys(state.safety).length ? `  safety: ${Object.keys(state.safety).join(", ")}` : "");
  $("record").checked = state.recording;
  $("log").innerHTML = state.messages.map((m) => `<li>${escape(m)}</li>`).join("");
}

function describeAxis(axis) {
  const parts = axis.map((v, i) => [AXIS_NAMES[i], v]).filter(([, v]) => Math.abs(v) > 0.01);
  return `<td>${parts.map(([n, v]) => `${n} ${v > 0 ? "+" : ""}${v.toFixed(2)}`).join("  ")}</td>`;
}

function showReply(reply) {
  const box = $("reply");
  if (reply.act === "record") {
    $("record-status").textContent = reply.recording ? `recording into ${reply.dataset}`
      : reply.episode === null ? "nothing recorded" : `saved episode ${reply.episode} to ${reply.dataset}`;
    return;
  }
  if (reply.accepted === false) {
    box.className = "refused";
    const hints = reply.suggestions && reply.suggestions.length ? ` Try: ${reply.suggestions.map((s) => `"${s}"`).join(", ")}` : "";
    box.textContent = `Not understood: ${reply.reason}.${hints}`;
  } else if (reply.act === "instruction" || reply.act === "correction") {
    box.className = "accepted";
    box.textContent = `${reply.act}: "${reply.text}" understood as "${reply.exemplar}"`;
  } else if (reply.act) {
    box.className = "accepted";
    box.textContent = reply.act === "pop" ? (reply.popped ? `popped "${reply.popped}"` : "nothing to pop") : reply.act;
  }
}

function showError(text) {
  $("reply").className = "refused";
  $("reply").textContent = text;
}

function escape(text) {
  return String(text).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
}

// --- input ---------------------------------------------------------------------------------
function keyboardZ() {
  const has = (...names) => names.some((n) => keys.has(n));
  const axis = (plus, minus) => (has(...plus) ? 1 : 0) - (has(...minus) ? 1 : 0);
  if (stickAxes === 6) {
    // teleop: W/S forward/back (+x away from the robot), A/D left/right (+y is the robot's left),
    // R/F up/down, J/L roll, I/K pitch, Q/E yaw
    return [axis(["ArrowUp", "w"], ["ArrowDown", "s"]), axis(["ArrowLeft", "a"], ["ArrowRight", "d"]),
      axis(["r"], ["f"]), axis(["l"], ["j"]), axis(["i"], ["k"]), axis(["q"], ["e"])];
  }
  return [axis(["ArrowRight", "d"], ["ArrowLeft", "a"]), axis(["ArrowUp", "w"], ["ArrowDown", "s"])];
}

function gamepadZ() {
  const pad = navigator.getGamepads ? [...navigator.getGamepads()].find((p) => p) : null;
  if (!pad) return null;
  const pressed = pad.buttons.map((b) => b.pressed);
  const edge = (i) => pressed[i] && !gamepadButtons[i];
  if (edge(0)) send({ type: "gripper", command: "toggle" });
  if (edge(1)) send({ type: "pop" });
  if (edge(9)) reset();
  gamepadButtons = pressed;
  const axis = (i) => (Math.abs(pad.axes[i] || 0) > DEADBAND ? pad.axes[i] : 0);
  const value = (i) => (pad.buttons[i] ? pad.buttons[i].value : 0);
  const z = stickAxes === 6
    // teleop: left stick x/y of the hand, right stick z (vertical) and yaw (horizontal),
    // triggers roll, bumpers pitch
    ? [-axis(1), -axis(0), -axis(3), value(7) - value(6), value(5) - value(4), -axis(2)]
    : [pad.axes[0] || 0, -(pad.axes[1] || 0)];
  return Math.hypot(...z) > DEADBAND ? z : null;
}

function currentZ() {
  const pad = gamepadZ();
  if (pad) return pad;
  const key = keyboardZ();
  if (key.some((v) => v)) return key;
  const z = new Array(stickAxes).fill(0);
  if (touch.active) [z[0], z[1]] = stickAxes === 6 ? [touch.z[1], -touch.z[0]] : touch.z;
  return z;
}

function sendInput() {
  if (role !== "controller") return;
  let z = currentZ();
  const norm = Math.hypot(...z);
  if (norm > 1) z = z.map((v) => v / norm);
  seq += 1;
  send({ type: "input", z, seq });
}

function typing() {
  return document.activeElement === $("utterance") || document.activeElement?.tagName === "INPUT" && document.activeElement.type === "number";
}

const STEER_KEYS = new Set(["ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "w", "a", "s", "d"]);
const TELEOP_KEYS = new Set(["r", "f", "j", "l", "i", "k", "q", "e"]);
document.addEventListener("keydown", (event) => {
  if (event.key === "Escape") {
    send({ type: "pop" });
    event.preventDefault();
    return;
  }
  if (typing()) return;
  const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
  if (STEER_KEYS.has(key) || (stickAxes === 6 && TELEOP_KEYS.has(key))) {
    keys.add(key);
    event.preventDefault();
  } else if (key === " ") {
    if (!event.repeat) send({ type: "gripper", command: "toggle" });
    event.preventDefault();
  }
});
document.addEventListener("keyup", (event) => keys.delete(event.key.length === 1 ? event.key.toLowerCase() : event.key));
window.addEventListener("blur", () => keys.clear());

function setupStick() {
  const canvas = $("stick");
  const context = canvas.getContext("2d");
  const radius = canvas.width / 2;
  const draw = () => {
    context.clearRect(0, 0, canvas.width, canvas.height);
    context.beginPath();
    context.arc(radius + touch.z[0] * radius * 0.8, radius - touch.z[1] * radius * 0.8, 18, 0, 2 * Math.PI);
    context.fillStyle = touch.active ? "#5c4d9a" : "#9990c0";
    context.fill();
  };
  const move = (event) => {
    if (!touch.active) return;
    const box = canvas.getBoundingClientRect();
    const z = [(event.clientX - box.left - radius) / (radius * 0.8), -(event.clientY - box.top - radius) / (radius * 0.8)];
    const norm = Math.hypot(...z);
    touch.z = norm > 1 ? z.map((v) => v / norm) : z;
    draw();
  };
  canvas.addEventListener("pointerdown", (event) => { touch.active = true; canvas.setPointerCapture(event.pointerId); move(event); });
  canvas.addEventListener("pointermove", move);
  const release = () => { touch.active = false; touch.z = [0, 0]; draw(); };
  canvas.addEventListener("pointerup", release);
  canvas.addEventListener("pointercancel", release);
  draw();
}

function reset() {
  const seed = Number($("seed").value);
  if (!Number.isInteger(seed) || seed < 0 || seed >= 2 ** 32) return showError("The seed must be a whole number from 0 to 4294967295.");
  send({ type: "reset", task: $("task").value, condition: $("condition").value, seed });
}

$("say-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const text = $("utterance").value;
  if (!text.trim()) return showError("Say something first.");
  if (send({ type: "say", text })) $("utterance").value = "";
  else showError("Not connected: the words were not sent.");
});
$("pop").addEventListener("click", () => send({ type: "pop" }));
$("gripper").addEventListener("click", () => send({ type: "gripper", command: "toggle" }));
$("reset").addEventListener("click", reset);
$("record").addEventListener("change", (event) => send({ type: "record", on: event.target.checked }));
document.querySelectorAll("[data-say]").forEach((b) => b.addEventListener("click", () => send({ type: "say", text: b.dataset.say })));

setupStick();
connect();
setInterval(sendInput, SEND_MS);

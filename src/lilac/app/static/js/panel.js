// The panel beside the view: what the robot is doing (pills, stack, reply, the numbers of the
// control space, gripper and subtasks over the view, messages) and the buttons that ask for
// something (say, pop, undo, gripper, reset, record). The episode controls (condition, task, seed,
// reset, record) are used only where the page has them: the human study's page has none (its plan
// sets the scene).
//
// The condition and task selectors show what is in force (the server's state). A person may pick
// another one: it stays picked, marked as pending, until Reset applies it (or they pick back).
//
// A real robot's desk has no simulated tasks or scene seeds: the page hides those and lists what
// is on the desk (the site's objects) and the instructions known (a run's, or those recorded).

import { link, on, send } from "./connection.js";

const $ = (id) => document.getElementById(id);
const AXIS_NAMES = ["x", "y", "z", "roll", "pitch", "yaw"];
const STICK_NAMES = { 2: ["left/right", "up/down"], 6: ["forward/back", "left/right", "up/down", "roll", "pitch", "yaw"] };
const EPISODE_CHOICES = ["task", "condition"];
const inForce = { task: null, condition: null }; // what the server's state last said
const picked = { task: false, condition: false }; // the person chose another one, for the next Reset
let realDesk = false; // a real robot's desk: no simulated tasks
let deskObjects = [];

export function escape(text) {
  return String(text).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
}

// Writes that change nothing are skipped: the state comes ten times a second, and every DOM
// change costs a layout and a repaint the 3D view then waits for.
function setHTML(id, html) {
  const element = $(id);
  if (element.dataset.html === html) return false;
  element.innerHTML = element.dataset.html = html;
  return true;
}

function setText(id, text, className) {
  const element = $(id);
  if (element.textContent !== text) element.textContent = text;
  if (className !== undefined && element.className !== className) element.className = className;
}

export function setPill(id, text, ok) {
  setText(id, text, "pill " + (ok === undefined ? "" : ok ? "ok" : "bad"));
}

export function showError(text) {
  setText("reply", text, "refused");
}

function setRole(role) {
  setPill("role", role === "controller" ? "you control the robot" : "watching", role === "controller");
}

// New options (every connection): a pick still on offer stays picked, the rest follow the next state.
function fill(name, values) {
  const select = $(name);
  if (!select) return;
  const choice = select.value;
  select.replaceChildren(...values.map((v) => new Option(v, v)));
  picked[name] = picked[name] && values.includes(choice);
  if (picked[name]) select.value = choice;
}

function hello(message) {
  setRole(message.role);
  fill("task", message.tasks);
  fill("condition", message.conditions);
  realDesk = message.tasks.length === 0;
  for (const id of ["task", "seed"]) {
    const label = $(id)?.closest("label");
    if (label) label.hidden = realDesk;
  }
  const say = $("utterance");
  if (realDesk && say && message.objects.length) say.placeholder = `e.g. pick up the ${message.objects[0]}`;
  deskObjects = realDesk ? message.objects : [];
  if ($("frame")) $("frame").textContent = message.frame === "robot" ? "directions: the robot's frame" : "directions: as you see them";
}

// Every state: a selector the person has not touched snaps to what is in force; one they changed
// keeps their choice and says it waits for Reset.
function showChoices(state) {
  const pending = [];
  for (const name of EPISODE_CHOICES) {
    const select = $(name);
    if (!select) continue;
    inForce[name] = state[name];
    if (select.value === state[name]) picked[name] = false;
    if (!picked[name] && select.value !== state[name]) select.value = state[name];
    select.classList.toggle("pending", picked[name]);
    if (picked[name]) pending.push(`${name} ${select.value}`);
  }
  if ($("pending")) setText("pending", pending.length ? `${pending.join(", ")}: applies on Reset (now ${EPISODE_CHOICES
    .filter((n) => picked[n]).map((n) => inForce[n]).join(", ")})` : "");
}

function showState(state) {
  window.lilacState = state; // for people poking at the page, and for the browser tests
  const held = state.lost ? `robot lost: ${state.lost}` : state.fault ? `fault: ${state.fault} (let go of the stick)`
    : !state.ready ? "homing" : state.paused ? "holding (between episodes)" : state.watchdog ? "holding (no input)"
    : state.stopped ? "stopped" : "";
  setPill("watchdog", held || "live", !held);
  setText("rate", state.loop && state.loop.period_ms_median ? `tick ${Math.round(state.loop.period_ms_median)} ms` : "");
  showChoices(state);
  const items = [];
  if (state.instruction) items.push(`<li><b>instruction:</b> ${escape(state.instruction)}${state.instruction_carried
    ? ' <span class="muted">(from the last episode: your next instruction replaces it)</span>' : ""}</li>`);
  state.stack.forEach((text, i) => items.push(`<li>${escape(text)} <span class="muted">(as "${escape(state.understood[i])}")</span></li>`));
  setHTML("stack", items.join("") || '<li class="muted">nothing yet: type an instruction</li>');
  const names = STICK_NAMES[state.axes.length] || [];
  if (!$("numbers")?.open) setHTML("axes", ""); // the table only while someone reads it
  else setHTML("axes", "<tbody>" + (state.axes
    .map((axis, i) => `<tr><td class="axis-${i}">${names[i] || i}</td>${describeAxis(axis)}</tr>`)
    .join("") || `<tr><td class="muted">${noSpace(state)}</td></tr>`) + "</tbody>");
  setHTML("subtasks", Object.entries(state.subtasks)
    .map(([name, done]) => `<span class="${done ? "done" : ""}">${done ? "&#10003; " : ""}${escape(name)}</span>`).join(""));
  setText("gripper-state", state.gripper_opening === null ? ""
    : `gripper ${state.gripper_closed ? "closed" : "open"} · ${(state.gripper_opening * 100).toFixed(1)} cm`,
  "chip" + (state.gripper_closed ? " closed" : ""));
  const ee = (state.ee || []).map((v) => v.toFixed(2)).join(", ");
  setText("status", `${state.robot} · t ${Math.floor(state.time)} s · hand (${ee})` +
    (Object.keys(state.safety).length ? ` · safety: ${Object.keys(state.safety).join(", ")}` : ""));
  if ($("record")) $("record").checked = state.recording;
  if ($("desk-words")) setHTML("desk-words", realDesk ? describeDesk(state) : "");
  if (setHTML("log", state.messages.map((m) => `<li>${escape(m)}</li>`).join(""))) $("log").scrollTop = $("log").scrollHeight;
  if ($("announce")) setText("announce", state.complete ? `Task complete: ${state.task}` : "");
}

function noSpace(state) {
  if (state.condition.split("-")[0] === "imitation") return "no control space: imitation moves on its own";
  return state.instruction ? "no control space" : "no control space yet: type an instruction";
}

function describeDesk(state) {
  const known = (state.instructions || []).map(([text, count]) =>
    `<li>${escape(text)}${count ? ` <span class="muted">(${count} recorded)</span>` : ""}</li>`).join("");
  const title = state.condition === "teleop" || state.condition === "kinesthetic" ? "Recorded this session" : "Instructions it knows";
  return `<p>On the desk: ${deskObjects.map(escape).join(", ") || "nothing registered"}</p>` +
    (known ? `<p>${title}:</p><ul>${known}</ul>` : "");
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
  if (reply.act === "reset") {
    picked.task = picked.condition = false; // applied: the selectors follow what is in force again
  }
  if (reply.accepted === false) {
    box.className = "refused";
    const hints = reply.suggestions && reply.suggestions.length ? ` Try: ${reply.suggestions.map((s) => `"${s}"`).join(", ")}` : "";
    box.textContent = `${describeRefusal(reply)}.${hints}`;
  } else if (reply.act === "instruction" || reply.act === "correction") {
    box.className = "accepted";
    box.textContent = describeAccepted(reply);
  } else if (reply.act) {
    box.className = "accepted";
    box.textContent = reply.act === "pop" ? (reply.popped ? `popped "${reply.popped}"` : "nothing to pop") : reply.act;
  }
}

// What was taken, and what it changed: a new task says so, and what it cleared; words for the
// task under way are a correction towards finishing it.
function describeAccepted(reply) {
  const understood = reply.spoken_meaning // said in the person's frame: theirs first, then the robot's
    ? `"${reply.text}" understood as ${reply.spoken_meaning} as you see it (the robot's "${reply.exemplar}")`
    : `"${reply.text}" understood as "${reply.exemplar}"`;
  if (reply.act === "correction" && reply.kind === "instruction") {
    return `correction: "${reply.text}": on with the task ("${reply.exemplar}"), towards finishing it`;
  }
  if (reply.act === "instruction" && (reply.new_task || reply.cleared)) {
    const cleared = reply.cleared ? ` \u2014 ${reply.cleared} correction${reply.cleared > 1 ? "s" : ""} cleared` : "";
    return `${reply.new_task ? `new task: ${reply.meaning}` : "instruction"}: ${understood}${cleared}`;
  }
  return `${reply.act}: ${understood}`;
}

// Words not understood, or understood and refused (a condition that takes no corrections, a full
// stack): the two are told apart, so a person does not rephrase words that were understood.
export function describeRefusal(reply) {
  if (reply.act !== "none" && reply.exemplar) return `Refused: ${reply.reason} (understood as "${reply.exemplar}")`;
  const reason = String(reply.reason || "");
  return /^not understood\b/i.test(reason) ? `Not understood${reason.slice("not understood".length)}` : `Not understood: ${reason}`;
}

export function reset() {
  if (!$("seed")) return; // a page without the episode controls
  const seed = Number($("seed").value);
  if (!Number.isInteger(seed) || seed < 0 || seed >= 2 ** 32) return showError("The seed must be a whole number from 0 to 4294967295.");
  send({ type: "reset", task: realDesk ? null : $("task").value, condition: $("condition").value, seed: realDesk ? null : seed });
}

export function setupPanel() {
  on("open", () => setPill("connection", "connected", true));
  on("close", (event) => {
    setPill("connection", `disconnected${event.reason ? ": " + event.reason : ""}`, false);
    setRole(link.role); // no control until the server says so again
  });
  on("hello", hello);
  on("role", (message) => setRole(message.role));
  on("state", showState);
  on("reply", showReply);
  on("error", (message) => showError(message.message));
  $("say-form").addEventListener("submit", (event) => {
    event.preventDefault();
    const box = $("utterance");
    const text = box.value;
    box.blur(); // sent or not, Enter gives the keys back to steering (Enter or "/" comes back)
    if (!text.trim()) return; // nothing typed: nothing to send, nothing to say about it
    if (send({ type: "say", text })) box.value = "";
    else showError("Not connected: the words were not sent.");
  });
  $("pop").addEventListener("click", () => send({ type: "pop" }));
  $("gripper").addEventListener("click", () => send({ type: "gripper", command: "toggle" }));
  $("reset")?.addEventListener("click", reset);
  $("record")?.addEventListener("change", (event) => {
    if (send({ type: "record", on: event.target.checked })) return;
    event.target.checked = !event.target.checked; // the robot's record mode did not change
    showError("Not connected: record mode was not changed.");
  });
  for (const name of EPISODE_CHOICES) {
    $(name)?.addEventListener("change", (event) => {
      picked[name] = event.target.value !== inForce[name];
      showChoices({ ...inForce });
    });
  }
  document.querySelectorAll("[data-say]").forEach((b) => b.addEventListener("click", () => send({ type: "say", text: b.dataset.say })));
  setRole(link.role);
}

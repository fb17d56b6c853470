// The stick: gamepad, keyboard or the on-screen stick, sent every 50 ms while this page controls.
// The robot runs on the server at 10 Hz; this page only sends the latest input, so typing, a
// slow frame or a lost message never blocks it (the server's watchdog holds the robot if input
// stops arriving). In teleop the stick has six axes: (x, y, z, roll, pitch, yaw) of the hand.

import { link, on, send } from "./connection.js";
import { reset } from "./panel.js";

const $ = (id) => document.getElementById(id);
const SEND_MS = 50;
const DEADBAND = 0.12;
const STEER_KEYS = new Set(["ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "w", "a", "s", "d"]);
// The stick's axes beyond the first two, in order, each on a pair of keys (plus, minus): teleop's
// z, roll, pitch and yaw, and a latent space's third to sixth (the gamepad's right stick gives its
// third and fourth).
export const MORE_AXIS_KEYS = [["r", "f"], ["l", "j"], ["i", "k"], ["q", "e"]];

const keys = new Set();
const touch = { active: false, z: [0, 0] };
let seq = 0;
let gamepadButtons = [];
let stickAxes = 2; // 6 in the teleop condition

// The key pairs of this stick's axes beyond the first two (all four in teleop).
const moreAxisKeys = () => MORE_AXIS_KEYS.slice(0, Math.max(0, stickAxes - 2));

function keyboardZ() {
  const has = (...names) => names.some((n) => keys.has(n));
  const axis = (plus, minus) => (has(...plus) ? 1 : 0) - (has(...minus) ? 1 : 0);
  const more = moreAxisKeys().map(([plus, minus]) => axis([plus], [minus]));
  if (stickAxes === 6) {
    // teleop: W/S forward/back (+x away from the robot), A/D left/right (+y is the robot's left),
    // R/F up/down, J/L roll, I/K pitch, Q/E yaw
    return [axis(["ArrowUp", "w"], ["ArrowDown", "s"]), axis(["ArrowLeft", "a"], ["ArrowRight", "d"]), ...more];
  }
  return [axis(["ArrowRight", "d"], ["ArrowLeft", "a"]), axis(["ArrowUp", "w"], ["ArrowDown", "s"]), ...more];
}

function steers(key) {
  return STEER_KEYS.has(key) || moreAxisKeys().some((pair) => pair.includes(key));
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
    : [pad.axes[0] || 0, -(pad.axes[1] || 0), -axis(3), axis(2), 0, 0].slice(0, stickAxes);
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
  if (link.role !== "controller") return;
  let z = currentZ();
  const norm = Math.hypot(...z);
  if (norm > 1) z = z.map((v) => v / norm);
  seq += 1;
  send({ type: "input", z, seq });
}

function typing() {
  const active = document.activeElement;
  return active?.tagName === "TEXTAREA" || (active?.tagName === "INPUT" && ["text", "number"].includes(active.type));
}

// Space presses a focused button, ticks a focused checkbox, opens a focused select or details
// summary: a person reaching a control with Tab uses it as on any page. Elsewhere it is the gripper.
function activatesWithSpace(element) {
  const tag = element?.tagName;
  return tag === "BUTTON" || tag === "SELECT" || tag === "SUMMARY" ||
    (tag === "INPUT" && ["checkbox", "radio", "button", "submit"].includes(element.type));
}

// What Enter presses on any page (a focused button, a summary that opens its details): Enter there
// is the person's press, not a way back to the box.
function pressedByEnter(element) {
  const tag = element?.tagName;
  return tag === "BUTTON" || tag === "SUMMARY" || (tag === "INPUT" && ["button", "submit"].includes(element.type));
}

// The keys steer in every state of the page: Enter (in the box) sends and leaves the box
// (panel.js); Enter or "/" elsewhere comes back to it; the arrows steer from an empty box too
// (there is no text to move through); a button pressed with the pointer gives the keys back.
function backToTheBox(event) {
  const box = $("utterance");
  if (!box || typing() || event.repeat || box.offsetParent === null) return false;
  if (!(event.key === "/" || (event.key === "Enter" && !pressedByEnter(document.activeElement)))) return false;
  box.focus();
  event.preventDefault();
  return true;
}

function setupKeys() {
  document.addEventListener("keydown", (event) => {
    if (event.key === "Escape") {
      send({ type: "pop" });
      if (typing()) document.activeElement.blur();
      event.preventDefault();
      return;
    }
    if (backToTheBox(event)) return;
    const emptyBox = document.activeElement === $("utterance") && !$("utterance").value;
    if (typing() && !(emptyBox && event.key.startsWith("Arrow"))) return;
    const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
    if (steers(key)) {
      keys.add(key);
      event.preventDefault();
    } else if (key === " " && !activatesWithSpace(document.activeElement)) {
      if (!event.repeat) send({ type: "gripper", command: "toggle" });
      event.preventDefault();
    }
  });
  document.addEventListener("keyup", (event) => keys.delete(event.key.length === 1 ? event.key.toLowerCase() : event.key));
  window.addEventListener("blur", () => keys.clear());
  document.addEventListener("click", (event) => {
    const button = event.target.closest?.("button");
    if (button && event.detail > 0) button.blur(); // a pointer press; a key press keeps its place
  });
}

function setupStick() {
  const canvas = $("stick");
  const context = canvas.getContext("2d");
  const radius = canvas.width / 2;
  const draw = () => {
    context.clearRect(0, 0, canvas.width, canvas.height);
    context.beginPath();
    context.arc(radius + touch.z[0] * radius * 0.8, radius - touch.z[1] * radius * 0.8, 16, 0, 2 * Math.PI);
    context.fillStyle = touch.active ? "#5c4d9a" : "#9990c0";
    context.fill();
  };
  const move = (event) => {
    if (!touch.active) return;
    const box = canvas.getBoundingClientRect();
    const scale = canvas.width / box.width;
    const z = [((event.clientX - box.left) * scale - radius) / (radius * 0.8), -((event.clientY - box.top) * scale - radius) / (radius * 0.8)];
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

export function setupInput() {
  on("state", (state) => { stickAxes = state.stick_axes || 2; });
  setupKeys();
  setupStick();
  setInterval(sendInput, SEND_MS);
}

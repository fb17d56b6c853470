// Push-to-talk: hold T, the gamepad's X button or the on-screen button to speak; let go to send.
//
// The clip (WebM/Opus from MediaRecorder) goes to the server as one binary WebSocket message; the
// server hears it off the control loop and says the words as typed words are said, so the reply
// is the typed reply plus what was heard (`reply.speech`). Nothing here touches the stick: it
// keeps sending while one speaks, and the text box works as before.
//
// setupSpeech(container): the button and the status line are built inside `container`.

import { link, on, sendBytes } from "./connection.js";
import { describeRefusal } from "./panel.js";

const KEY = "t";
const GAMEPAD_BUTTON = 2; // X on a standard-mapping pad (A gripper, B pop, Start reset)
const MAX_SECONDS = 8; // the server refuses longer clips
const MIME = "audio/webm;codecs=opus";

export function setupSpeech(container) {
  const button = document.createElement("button");
  button.type = "button";
  button.id = "talk";
  button.textContent = "Hold to talk";
  button.title = `hold ${KEY.toUpperCase()} (or the gamepad's X) and speak; let go to send`;
  const status = document.createElement("span");
  status.id = "speech-status";
  status.setAttribute("role", "status");
  container.replaceChildren(button, status);

  // What the browser tests (and a curious person) can read: the phase, the last reply, the timing.
  const speech = (window.lilacSpeech = { phase: "idle", heard: null, reply: null, releaseToReplyMs: [] });
  let stream = null;
  let recorder = null;
  let released = null; // performance.now() at the release that sent the clip now being heard
  const holders = new Set(); // what holds the talk button down: "key", "pad", "pointer"
  let padWasDown = false;
  let tooLong = null;

  const show = (phase, text) => {
    speech.phase = phase;
    status.textContent = text;
    status.className = `muted speech-${phase}`;
    button.classList.toggle("listening", phase === "listening");
  };
  show("idle", `hold ${KEY.toUpperCase()} to talk`);

  on("hello", (hello) => {
    button.disabled = !hello.speech;
    if (!hello.speech) show("off", "speech is off on this server");
  });

  async function microphone() {
    if (stream) return stream;
    if (!navigator.mediaDevices || !window.MediaRecorder) throw new Error("this page cannot record (it needs localhost or https)");
    stream = await navigator.mediaDevices.getUserMedia({ audio: { channelCount: 1, echoCancellation: true, noiseSuppression: true } });
    return stream;
  }

  async function press(source) {
    const first = holders.size === 0;
    holders.add(source);
    if (!first || recorder || button.disabled) return;
    if (link.role !== "controller") return show("refused", "watching: another page controls the robot");
    let input;
    try {
      input = await microphone();
    } catch (error) {
      holders.clear();
      return show("refused", `no microphone: ${error.message}`);
    }
    if (holders.size === 0) return; // let go while the microphone was opening
    const chunks = [];
    recorder = new MediaRecorder(input, MediaRecorder.isTypeSupported(MIME) ? { mimeType: MIME } : {});
    recorder.ondataavailable = (event) => event.data.size && chunks.push(event.data);
    recorder.onstop = () => finish(chunks, recorder.mimeType);
    recorder.start();
    tooLong = setTimeout(() => {
      tooLong = "over";
      recorder && recorder.stop();
    }, MAX_SECONDS * 1000);
    show("listening", "listening...");
  }

  function release(source) {
    holders.delete(source);
    if (holders.size || !recorder || recorder.state !== "recording") return;
    released = performance.now();
    clearTimeout(tooLong);
    recorder.stop();
  }

  async function finish(chunks, type) {
    recorder = null;
    if (tooLong === "over") {
      tooLong = null;
      holders.clear();
      return show("refused", `too long: hold to talk for one thing at a time (at most ${MAX_SECONDS} s)`);
    }
    const clip = await new Blob(chunks, { type }).arrayBuffer();
    if (!sendBytes(clip)) return show("refused", "not connected: the words were not sent");
    show("hearing", "hearing...");
  }

  on("reply", (reply) => {
    if (!reply.speech) return;
    if (released !== null) speech.releaseToReplyMs.push(Math.round(performance.now() - released));
    released = null;
    speech.heard = reply.speech.heard;
    speech.reply = reply;
    if (!reply.speech.heard) return show("refused", reply.reason);
    if (!reply.accepted) return show("heard", `heard "${reply.speech.heard}": ${describeRefusal(reply)}`);
    show("heard", `heard "${reply.speech.heard}" as ${reply.exemplar ? `${reply.act} "${reply.exemplar}"` : reply.act}`);
  });

  // The three ways to hold the button. The key works unless the person is typing.
  const typing = () => ["INPUT", "TEXTAREA", "SELECT"].includes(document.activeElement?.tagName);
  document.addEventListener("keydown", (event) => {
    if (event.key.toLowerCase() !== KEY || event.repeat || typing()) return;
    event.preventDefault();
    press("key");
  });
  document.addEventListener("keyup", (event) => event.key.toLowerCase() === KEY && release("key"));
  window.addEventListener("blur", () => release("key"));
  button.addEventListener("pointerdown", (event) => {
    button.setPointerCapture(event.pointerId);
    press("pointer");
  });
  for (const name of ["pointerup", "pointercancel"]) button.addEventListener(name, () => release("pointer"));
  setInterval(() => {
    const pad = navigator.getGamepads ? [...navigator.getGamepads()].find((p) => p) : null;
    const down = Boolean(pad && pad.buttons[GAMEPAD_BUTTON] && pad.buttons[GAMEPAD_BUTTON].pressed);
    if (down && !padWasDown) press("pad");
    if (!down && padWasDown) release("pad");
    padWasDown = down;
  }, 50);
}

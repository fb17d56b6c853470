// The participant's page of the human study, on top of the control page (/static/js/main.js: the
// view, the stick, the say pane): consent, the questions about them, the instructions, each
// method's description (by its neutral name only), the task videos (played to their end), the
// practice and the timed trials (with the live subtask scores), the questionnaires, the breaks.
//
// The server owns the state: every tick's state carries the study's status (state.study:
// step, phase, time, subtasks, paused, on a break), and every request is answered with the
// current step's full content, so a reload, a closed tab or a restarted server shows the same
// step. The experimenter starts the session from their own screen; nothing here can. Everything
// from the server is shown with textContent, never as HTML. The keys: Enter on the focused
// button moves on, Tab and the arrow keys answer the forms; an episode starts with the cursor in
// the text box (an Enter there before the task is said leaves it there), Enter sends and the keys
// steer, and Enter puts the cursor back in the box.

import { on, send } from "/static/js/connection.js";
import { blocks, buildForm, element, formAnswers, scaleItem } from "./forms.js";

const byId = (id) => document.getElementById(id);
const SECTIONS = ["waiting", "page", "consent", "about-you", "questionnaire", "episode"];
const TITLES = {
  survey: "How much do you agree with each statement, about the method you just used?",
  workload: "How demanding was the method you just used? Mark each scale.",
};
const study = {
  status: null, // the last state.study
  instruction: null, // the instruction in force (the last state's)
  content: null, // the last full content (a "study" reply)
  shown: null, // the key of the content shown
  asked: null, // the key a "show" was sent for
  form: null, // the step whose form or questionnaire is built (rebuilding would take the focus away)
  phase: null, // the episode phase last shown (focus moves when it changes)
  declining: false, // "I do not agree" pressed once: the second press confirms
};

function request(action, fields = {}) {
  const message = { type: "study", action, ...fields };
  if (study.status && study.status.participant && action !== "show") message.step = study.status.step;
  if (!send(message)) showError("Not connected: try again in a moment.");
}

function keyOf(status) {
  return status.participant ? `${status.participant}:${status.step}:${status.declined}` : null;
}

function show(section) {
  for (const name of SECTIONS) byId(name).hidden = name !== section;
  document.body.classList.toggle("in-episode", section === "episode");
  if (section !== "page") unload(byId("task-video"));
}

function unload(video) {
  video.pause();
  if (video.hasAttribute("src")) {
    video.removeAttribute("src");
    video.load(); // drop the old one: nothing keeps playing, or takes room, on a step without a video
  }
  video.hidden = true;
}

const ERRORS = { consent: "consent-error", demographics: "about-error", survey: "questionnaire-error",
  workload: "questionnaire-error", practice: "episode-error", trial: "episode-error" };

function showError(text) {
  const kind = study.content ? study.content.content.kind : "";
  byId(ERRORS[kind] || "page-error").textContent = text;
}

function clearErrors() {
  for (const id of new Set([...Object.values(ERRORS), "page-error"])) byId(id).textContent = "";
}

// After a curtain: the focus back where the step wants it (Continue, Start), as it was before.
function refocus(status) {
  if (status.kind === "practice" || status.kind === "trial") {
    if (status.phase === "ready") setTimeout(() => focus("start"));
    if (status.phase === "ended") setTimeout(() => focus("episode-continue"));
  } else if (!byId("page").hidden) setTimeout(() => focus("continue"));
}

function focus(id) {
  const target = byId(id);
  const active = document.activeElement;
  const typing = active && ["INPUT", "TEXTAREA"].includes(active.tagName);
  if (!target.hidden && !target.disabled && !typing) target.focus();
}

// --- server messages ----------------------------------------------------------------------------
on("hello", () => { study.asked = null; });
on("state", (state) => {
  study.instruction = state.instruction;
  if (state.study) onStatus(state.study);
});
on("study", onContent);
on("error", (message) => { if (study.content) showError(message.message); });
on("reply", () => {
  if (document.activeElement === byId("utterance")) byId("utterance").blur(); // answered: the keys steer again
});

function onStatus(status) {
  study.status = status;
  byId("paused").hidden = !status.paused;
  byId("on-break").hidden = !status.on_break;
  const curtain = Boolean(status.paused || status.on_break);
  if (byId("study").inert && !curtain) refocus(status); // the curtain took the focus with it
  byId("study").inert = curtain; // nothing under the curtain takes a key or a click
  const key = keyOf(status);
  if (!key) {
    if (study.content) study.content = study.shown = study.form = null;
    show("waiting");
    byId("study-progress").textContent = "";
    return;
  }
  if (key !== study.shown && key !== study.asked) {
    study.asked = key;
    request("show");
  }
  if (key === study.shown) live(status);
}

function onContent(message) {
  study.content = message;
  clearErrors();
  study.shown = keyOf(message);
  render(message);
  if (message.error) showError(message.error);
  if (message.participant) live(message);
}

// --- the steps ----------------------------------------------------------------------------------
function render(message) {
  const content = message.content;
  if (content.kind === "waiting") return show("waiting");
  byId("study-progress").textContent = content.kind === "declined" ? "" : `step ${message.step + 1} of ${message.steps}`;
  if (content.kind === "consent") return renderConsent(content);
  if (content.kind === "demographics") return renderAbout(message, content);
  if (content.kind === "survey" || content.kind === "workload") return renderQuestionnaire(message, content);
  if (content.kind === "practice" || content.kind === "trial") return renderEpisode(message, content);
  renderPage(message, content);
}

function renderPage(message, content) {
  show("page");
  byId("page-method").textContent = content.method || "";
  blocks(byId("page-blocks"), content.blocks);
  byId("page-task").textContent = content.task_text ? `The task: ${content.task_text}` : "";
  const video = byId("task-video");
  const playing = content.kind === "video" && content.video;
  if (playing && video.getAttribute("src") !== content.video) {
    video.src = content.video;
    video.hidden = false;
    video.play().catch(() => { byId("video-state").textContent = "Press Watch again to play the video."; });
  } else if (!playing) {
    unload(video);
  }
  byId("page-video-missing").hidden = !(content.kind === "video" && !content.video);
  byId("continue").hidden = ["done", "declined"].includes(content.kind) || (content.kind === "video" && !content.video);
  updateVideo(message);
  focus("continue");
}

function updateVideo(status) {
  const isVideo = study.content && study.content.content.kind === "video" && study.content.content.video;
  const button = byId("continue");
  const opened = button.disabled && !(isVideo && !status.watched);
  button.disabled = Boolean(isVideo && !status.watched);
  if (opened) focus("continue"); // the video's end, however its news arrives: the keys go on from here
  byId("replay").hidden = !(isVideo && status.watched);
  byId("video-state").textContent = !isVideo ? "" : status.watched ? "" : "The video plays to its end; then Continue.";
}

function renderConsent(content) {
  show("consent");
  blocks(byId("consent-blocks"), content.blocks);
  study.declining = false;
  byId("consent-decline").textContent = "I do not agree";
}

function renderAbout(message, content) {
  show("about-you");
  if (study.form === message.step) return;
  study.form = message.step;
  buildForm(byId("about-items"), content.form);
  const first = byId("about-items").querySelector("input");
  if (first) first.focus();
}

function renderQuestionnaire(message, content) {
  show("questionnaire");
  byId("questionnaire-method").textContent = content.method || "";
  byId("questionnaire-title").textContent = TITLES[content.kind];
  byId("comment-row").hidden = content.kind !== "survey";
  byId("submit").disabled = content.submitted;
  const fine = content.values.length > 11; // the NASA-TLX's 21 marks: the ends are labelled, not each mark
  if (study.form !== message.step) {
    study.form = message.step;
    for (const [timer] of waiting.values()) clearTimeout(timer); // a form of an earlier step
    waiting.clear();
    byId("comment").value = "";
    const container = byId("questionnaire-items");
    container.replaceChildren();
    for (const item of content.items) container.append(scaleItem(item, content.values, fine, answerSoon));
    const first = container.querySelector("input");
    if (first) first.focus();
  }
  for (const set of byId("questionnaire-items").querySelectorAll("fieldset")) {
    if (waiting.has(set.dataset.item)) continue; // the person's newer choice is on its way
    const given = content.answers[set.dataset.item];
    set.classList.toggle("answered", given !== undefined);
    for (const radio of set.querySelectorAll("input")) radio.checked = Number(radio.value) === given;
  }
}

// An answer is sent once the choice settles: the arrow keys pass over several on the way, and
// each would be a message (the server allows a few a second). Submit sends what is still waiting.
const waiting = new Map(); // item -> [timer, value]
const SETTLE_MS = 400;

function answerSoon(item, value, delay = SETTLE_MS) {
  clearTimeout(waiting.get(item)?.[0]);
  const timer = setTimeout(() => {
    if (sendAnswer(item, value)) waiting.delete(item);
    else answerSoon(item, value, 1000); // not connected: kept (still ticked) and sent once the page is back
  }, delay);
  waiting.set(item, [timer, value]);
}

function sendAnswer(item, value) {
  const message = { type: "study", action: "answer", step: study.status.step, item, value };
  return send(message);
}

function sendWaiting() {
  for (const [item, [timer, value]] of waiting) {
    clearTimeout(timer);
    if (!sendAnswer(item, value)) return false;
    waiting.delete(item);
  }
  return true;
}

function renderEpisode(message, content) {
  show("episode");
  const what = content.kind === "practice" ? "Practice" : `Trial ${message.trial + 1} of ${message.trials}`;
  byId("episode-method").textContent = `${content.method}. ${what}`;
  byId("episode-title").textContent = content.task_text;
  study.phase = null;
}

function clock(seconds) {
  const whole = Math.max(0, Math.round(seconds));
  return `${Math.floor(whole / 60)}:${String(whole % 60).padStart(2, "0")}`;
}

// The parts of a step that change while it is shown: the video's state, an episode's phase, time, scores.
function live(status) {
  updateVideo(status);
  if (status.kind !== "practice" && status.kind !== "trial") return;
  const running = status.phase === "running";
  byId("start").hidden = status.phase !== "ready";
  byId("episode-continue").hidden = status.phase !== "ended";
  const limit = status.seconds;
  byId("timer").textContent = running ? `${clock(limit - (status.elapsed || 0))} left`
    : status.phase === "ended" && status.result ? `used ${clock(status.result.seconds || 0)} of ${clock(limit)}`
    : `${clock(limit)} to do it`;
  const scores = status.phase === "ended" && status.result ? status.result.subtasks : null; // live: on the status
  const container = byId("study-subtasks");
  container.replaceChildren();
  for (const [name, done] of Object.entries(scores || {})) container.append(element("span", name, done ? "done" : ""));
  const result = status.phase === "ended" && status.result;
  byId("episode-result").textContent = status.phase === "ready"
    ? (status.attempt ? "This one runs again. Press Start when you are ready." : "Press Start when you are ready.")
    : !result ? ""
    : result.outcome === "complete" ? `Done in ${result.seconds_to_complete} s.`
    : result.outcome === "time_limit" ? "Time is up." : "The experimenter ended this one.";
  if (status.phase !== study.phase) {
    study.phase = status.phase;
    // An episode begins with saying the task: the cursor waits in the box (the arrows steer from
    // it while it is empty), and the last episode's reply is not this one's.
    if (status.phase === "running") {
      byId("reply").textContent = "";
      byId("utterance").focus();
    }
    if (status.phase === "ready") focus("start");
    if (status.phase === "ended") {
      if (document.activeElement === byId("utterance")) byId("utterance").blur(); // the time is up
      focus("episode-continue");
    }
  }
}

// Before the task is said there is nothing to steer, so Enter on the empty box (the habit of
// "Enter to type") keeps the cursor there instead of giving the keys to the stick. Capturing at
// the document runs before the say pane's own Enter.
document.addEventListener("submit", (event) => {
  const running = study.status && study.status.phase === "running";
  if (event.target.id !== "say-form" || !running || study.instruction || byId("utterance").value.trim()) return;
  event.preventDefault();
  event.stopPropagation();
}, true);

// --- what the page sends ------------------------------------------------------------------------
byId("continue").addEventListener("click", () => request("next"));
byId("episode-continue").addEventListener("click", () => request("next"));
byId("start").addEventListener("click", () => {
  request("start");
  byId("start").blur(); // the keys steer, not press the button again
});
const video = byId("task-video");
video.addEventListener("ended", () => {
  if (study.status && !study.status.watched) request("video");
  byId("replay").hidden = false;
  focus("continue");
});
byId("replay").addEventListener("click", () => {
  video.currentTime = 0;
  video.play().catch(() => {});
});
byId("consent-agree").addEventListener("click", () => request("consent", { agreed: true }));
byId("consent-decline").addEventListener("click", () => {
  if (!study.declining) {
    study.declining = true;
    byId("consent-decline").textContent = "Yes: I do not want to take part";
    byId("consent-error").textContent = "Press it again to confirm. You can also agree instead.";
    return;
  }
  request("consent", { agreed: false });
});
byId("about-form").addEventListener("submit", (event) => {
  event.preventDefault();
  request("demographics", { answers: formAnswers(byId("about-items")) });
});
byId("questionnaire-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const missing = [...byId("questionnaire-items").querySelectorAll("fieldset")].filter((set) => !set.querySelector("input:checked"));
  if (missing.length) {
    missing[0].querySelector("input").focus();
    return showError(`Please answer every statement (${missing.length} left).`);
  }
  if (!sendWaiting()) return showError("Not connected: try again in a moment (your answers are kept).");
  request("submit", { comment: byId("comment").value });
});
// Outside an episode the keys answer the forms: Space ticks, the arrows move within a question.
// The control page's stick (js/input.js) would take them for the robot, which holds anyway.
const STEERING = new Set([" ", "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "w", "a", "s", "d", "W", "A", "S", "D"]);
window.addEventListener("keydown", (event) => {
  if (byId("episode").hidden && STEERING.has(event.key)) event.stopPropagation();
}, true);

// The human study's page flow, on top of the control page (js/main.js, which dispatches every
// server message as a "lilac-message" event and sends with `window.lilacSend`): the participant id,
// the instructions, each method's description, the task videos, the practice and the timed trials
// (with the live subtask scores), the questionnaire, and the experimenter's panel.
//
// The server owns the state: every tick's state carries the study's light view (state.study:
// participant, step, phase, time, subtasks), and every study request is answered with the current
// step's full content, so a reload, a closed tab or a restarted server shows the same step. This
// page remembers only the participant it joined, to join again by itself after a server restart
// (same URL and token). Everything from the server is shown with textContent, never as HTML.
"use strict";

const byId = (id) => document.getElementById(id);
const SECTIONS = ["join", "page", "survey", "episode"];
const study = {
  view: null, // the last state.study
  content: null, // the last full content (a "study" reply)
  shown: null, // "participant:step" of the content shown
  asked: null, // the key a "show" was sent for
  participant: null, // the participant this page joined
  rejoined: false, // a join was sent since the last hello
  controller: false,
};

function request(action, fields = {}) {
  const message = { type: "study", action, ...fields };
  if (study.view && study.view.participant && !["join", "show", "leave"].includes(action)) message.step = study.view.step;
  if (!window.lilacSend(message)) showError("Not connected: try again in a moment.");
}

function show(section) {
  for (const name of SECTIONS) byId(name).hidden = name !== section;
}

function showError(text) {
  const kind = study.content ? study.content.content.kind : "join";
  const target = { join: "join-error", survey: "survey-error", practice: "episode-error", trial: "episode-error" }[kind] || "page-error";
  byId(target).textContent = text;
  byId("exp-error").textContent = text;
}

function clearErrors() {
  for (const id of ["join-error", "page-error", "survey-error", "episode-error", "exp-error"]) byId(id).textContent = "";
}

function blocks(container, list) {
  container.replaceChildren();
  for (const block of list || []) {
    if (block.kind === "title") container.append(element("h3", block.text));
    else if (block.kind === "paragraph") container.append(element("p", block.text));
    else if (block.kind === "list") {
      const ul = document.createElement("ul");
      for (const item of block.items) ul.append(element("li", item));
      container.append(ul);
    }
  }
}

function element(tag, text) {
  const node = document.createElement(tag);
  node.textContent = text;
  return node;
}

// --- server messages --------------------------------------------------------------------------
document.addEventListener("lilac-message", (event) => {
  const message = event.detail;
  if (message.type === "hello") {
    study.rejoined = false;
    study.asked = null;
    study.controller = message.role === "controller";
  } else if (message.type === "role") study.controller = message.role === "controller";
  else if (message.type === "state" && message.study) onView(message.study);
  else if (message.type === "study") onContent(message);
  else if (message.type === "error" && study.content) showError(message.message);
  else if (message.type === "reply" && message.accepted && document.activeElement === byId("utterance")) {
    byId("utterance").blur(); // understood: the keys steer again
  }
});

function onView(view) {
  study.view = view;
  if (!view.participant) {
    if (study.participant && !study.rejoined && study.controller) {
      study.rejoined = true; // the server restarted: join again, it resumes at the same step
      request("join", { participant: study.participant });
    } else if (!study.content || study.content.participant) {
      renderJoin(view);
    }
    return;
  }
  const key = `${view.participant}:${view.step}`;
  if (key !== study.shown && key !== study.asked) {
    study.asked = key;
    request("show");
  }
  if (key === study.shown) live(view);
}

function onContent(message) {
  study.content = message;
  clearErrors();
  if (message.participant) study.participant = message.participant;
  study.shown = message.participant ? `${message.participant}:${message.step}` : null;
  render(message);
  if (message.error) showError(message.error);
  if (message.participant) live(message);
}

// --- the steps --------------------------------------------------------------------------------
function renderJoin(view) {
  show("join");
  study.content = null;
  byId("join-hint").textContent = view.ids ? `This plan's ids: ${view.ids}.` : "";
  byId("study-progress").textContent = "";
}

function render(message) {
  const content = message.content;
  if (content.kind === "join") return renderJoin(message);
  byId("study-progress").textContent = `${message.participant}: step ${message.step + 1} of ${message.steps}`;
  if (content.kind === "survey") return renderSurvey(content);
  if (content.kind === "practice" || content.kind === "trial") return renderEpisode(message, content);
  show("page");
  byId("page-method").textContent = content.method || "";
  blocks(byId("page-blocks"), content.blocks);
  byId("page-task").textContent = content.task_text ? `The task: ${content.task_text}` : "";
  const video = byId("task-video");
  video.hidden = !(content.kind === "video" && content.video);
  byId("page-video-missing").hidden = !(content.kind === "video" && !content.video);
  if (content.kind === "video" && content.video) {
    if (video.getAttribute("src") !== content.video) video.src = content.video;
  } else {
    video.removeAttribute("src");
  }
  byId("continue").hidden = content.kind === "done";
}

function renderSurvey(content) {
  show("survey");
  byId("survey-method").textContent = content.method || "";
  byId("survey-low").textContent = content.low;
  byId("survey-high").textContent = content.high;
  const body = byId("survey-items").tBodies[0];
  body.replaceChildren();
  for (const item of content.items) {
    const row = document.createElement("tr");
    row.dataset.item = item.id;
    const statement = element("td", item.text);
    statement.className = "statement";
    row.append(statement, document.createElement("td"));
    const scale = document.createElement("td");
    for (let value = 1; value <= content.points; value++) {
      const label = document.createElement("label");
      const radio = document.createElement("input");
      Object.assign(radio, { type: "radio", name: `item-${item.id}`, value: String(value) });
      radio.checked = content.answers[item.id] === value;
      radio.addEventListener("change", () => {
        row.classList.add("answered");
        request("answer", { item: item.id, value });
      });
      label.append(radio, document.createTextNode(` ${value} `));
      scale.append(label);
    }
    row.classList.toggle("answered", item.id in content.answers);
    row.append(scale, document.createElement("td"));
    body.append(row);
  }
  byId("submit").disabled = content.submitted;
}

function renderEpisode(message, content) {
  show("episode");
  const what = content.kind === "practice" ? "Practice" : `Trial ${message.trial + 1} of ${message.trials}`;
  byId("episode-method").textContent = `${content.method}: ${what}`;
  byId("episode-title").textContent = content.task_text;
}

// The parts of an episode step that change while it is shown: its phase, time, scores, result.
function live(view) {
  const info = [`participant ${view.participant}`, `step ${view.step + 1}/${view.steps} ${view.kind}`];
  if (view.condition) info.push(`condition ${view.condition}`);
  if (view.task) info.push(`task ${view.task}`, `scene ${view.seed}`);
  if (view.kind === "practice" || view.kind === "trial") info.push(`attempt ${view.attempt}`, view.phase);
  byId("exp-info").textContent = info.join(" · ");
  const episode = view.kind === "practice" || view.kind === "trial";
  byId("abort").disabled = !(episode && view.phase === "running");
  byId("redo").disabled = !(episode && (view.phase === "running" || view.phase === "ended"));
  byId("exp-score").hidden = !(episode && view.manual && view.phase === "running");
  if (!episode) return;
  const running = view.phase === "running";
  byId("start").hidden = view.phase !== "ready";
  byId("episode-continue").hidden = view.phase !== "ended";
  const left = running ? Math.max(0, view.seconds - (view.elapsed || 0)) : view.seconds;
  byId("timer").textContent = `${Math.floor(left / 60)}:${String(Math.floor(left % 60)).padStart(2, "0")}`;
  const scores = running ? view.subtasks : view.result ? view.result.subtasks : null;
  const container = byId("study-subtasks");
  container.replaceChildren();
  for (const [name, done] of Object.entries(scores || {})) {
    const span = element("span", name);
    if (done) span.className = "done";
    container.append(span);
  }
  if (running && view.manual) {
    document.querySelectorAll("#exp-score input").forEach((box) => { box.checked = Boolean(view.subtasks[box.dataset.subtask]); });
  }
  const result = view.phase === "ended" && view.result;
  byId("episode-result").textContent = !result ? (view.phase === "ready" ? "Press Start when you are ready." : "")
    : result.outcome === "complete" ? `Done in ${result.seconds_to_complete} s.`
    : result.outcome === "time_limit" ? "Time is up." : "The experimenter ended this one.";
}

// --- what the page sends ------------------------------------------------------------------------
byId("join-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const id = byId("participant").value.trim();
  if (!id) return showError("Enter the participant id from the plan (for example P01).");
  study.participant = null;
  request("join", { participant: id });
});
byId("continue").addEventListener("click", () => request("next"));
byId("episode-continue").addEventListener("click", () => request("next"));
byId("start").addEventListener("click", () => {
  request("start");
  byId("start").blur(); // the keys steer, not press the button again
});
byId("task-video").addEventListener("ended", () => request("video"));
byId("survey-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const missing = [...byId("survey-items").tBodies[0].rows].filter((row) => !row.querySelector("input:checked"));
  if (missing.length) return showError(`Please answer every statement (${missing.length} left).`);
  request("submit");
});
byId("abort").addEventListener("click", () => request("abort", { reason: byId("exp-reason").value }));
byId("redo").addEventListener("click", () => request("redo", { reason: byId("exp-reason").value }));
byId("leave").addEventListener("click", () => {
  study.participant = null;
  request("leave");
});
document.querySelectorAll("#exp-score input").forEach((box) => box.addEventListener("change", () => {
  request("score", { subtask: box.dataset.subtask, done: box.checked });
}));
document.addEventListener("keydown", (event) => {
  const active = document.activeElement;
  const typing = active && (active.tagName === "INPUT" && ["text", "number"].includes(active.type));
  if (event.key === "Enter" && !typing && !byId("episode").hidden && study.view && study.view.phase === "running") {
    byId("utterance").focus();
    event.preventDefault();
  }
});

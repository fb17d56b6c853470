// Push-to-talk on this page: js/speech.js, given the hooks app.js exposes (window.lilacPage).
import { setupSpeech } from "./speech.js";

setupSpeech(window.lilacPage, document.getElementById("speech"));

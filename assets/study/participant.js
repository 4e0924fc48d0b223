// The participant's page: every change comes from the engine as a numbered
// event (replayed when the page reconnects); the page answers with POSTs.
"use strict";

const params = new URLSearchParams(location.search);
const token = params.get("token");
const pageId = sessionStorage.getItem("affcore-page") || (() => {
  const bytes = new Uint8Array(12);
  crypto.getRandomValues(bytes);
  const id = Array.from(bytes, b => b.toString(16).padStart(2, "0")).join("");
  sessionStorage.setItem("affcore-page", id);
  return id;
})();
const $ = id => document.getElementById(id);
const state = { stage: "waiting", round: 0, waiting: false, questionnaire: 0, items: null, source: null };
// How long after the engine made each event this page showed it (the
// engine stamps them; a replayed event's lag is its age): for measuring.
const shown = [];
window.affcoreShown = shown;
// Speech is only for what happens now, not for events replayed on a reload.
let spokenUpTo = Number(sessionStorage.getItem("affcore-spoken") || "-1");

function withToken(path) {
  if (!token) return path;
  return path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token);
}

async function post(path, body) {
  const response = await fetch(withToken(path), {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
  });
  let reply = {};
  try { reply = await response.json(); } catch (_) { /* an empty body */ }
  if (!response.ok) throw Object.assign(new Error(reply.error || response.statusText), { status: response.status });
  return reply;
}

function act(action) {
  return post("/api/act", { page: pageId, action });
}

// The camera and the microphone, with consent: opened once (again after a
// reload), sampled while the participant is with the robot.
Senses.onStatus = text => { $("sees").textContent = text; };
Senses.onDevices = devices => act({ type: "devices", ...devices }).catch(() => {});

function sense() {
  if (!state.perceiving) return;
  if (state.stage === "introduction" || state.stage === "negotiation") {
    Senses.run(chunk => post("/api/sense", { page: pageId, ...chunk }));
  } else if (state.stage === "rules") {
    Senses.preview();
  } else {
    Senses.pause();
  }
}

async function reopenSenses() {
  // A reload lost the devices the consent opened: open them again.
  if (!state.recording || Senses.opened || state.triedDevices) return;
  state.triedDevices = true;
  const devices = await Senses.open();
  await act({ type: "devices", ...devices }).catch(() => {});
}

function show(stage) {
  state.stage = stage;
  for (const section of document.querySelectorAll("main > section")) {
    section.hidden = section.id !== "stage-" + stage;
  }
  const focus = { consent: "consent-go", rules: "ready", debriefing: "finish" }[stage];
  if (focus) $(focus).focus();
}

function say(text, event, seq) {
  $("says").textContent = text;
  if (seq <= spokenUpTo || !("speechSynthesis" in window)) return;
  spokenUpTo = seq;
  sessionStorage.setItem("affcore-spoken", String(seq));
  const utterance = new SpeechSynthesisUtterance(text);
  utterance.lang = event.language || "en-GB";
  utterance.rate = Math.min(2, Math.max(0.5, event.speed || 1));
  utterance.pitch = Math.min(2, Math.max(0, 1 + (event.pitch || 0)));
  speechSynthesis.speak(utterance);
}

function setOffer(e) {
  state.round = e.round;
  state.waiting = true;
  $("offer-you").textContent = e.participant;
  $("offer-nico").textContent = e.robot;
  const bonbons = n => n + (n === 1 ? " bonbon" : " bonbons");
  $("bonbons-you").textContent = bonbons(e.bonbons);
  $("bonbons-nico").textContent = bonbons(e.robot_bonbons);
  $("accept").disabled = false;
  $("reject").disabled = false;
  $("negotiation-status").textContent = "Offer " + e.round + ": do you accept?";
  $("accept").focus();
}

function answered() {
  state.waiting = false;
  $("accept").disabled = true;
  $("reject").disabled = true;
}

function devicesChanged(e) {
  state.perceiving = e.perceiving;
  const lost = "NICO cannot use this computer's camera" + (e.device_error ? " (" + e.device_error + ")" : "") +
    ": NICO plays from your answers alone.";
  $("mode").textContent = e.perceiving
    ? "NICO watches and listens to you while you play."
    : e.recording === false ? "You chose not to be recorded: NICO plays from your answers alone." : lost;
  if (!e.perceiving) {
    Senses.pause();
    // Said where the participant is now, too (the camera may go mid-game).
    if (e.recording !== false) $("sees").textContent = lost;
  }
}

const handlers = {
  stage(e) {
    if (e.stage === "rules") {
      state.recording = e.recording;
      devicesChanged(e);
    }
    if (e.stage === "introduction") {
      const bar = $("intro-progress");
      bar.max = Math.max(1, e.chunks);
      bar.value = 0;
      const started = Date.now();
      clearInterval(state.introTimer);
      state.introTimer = setInterval(() => {
        bar.value = Math.min(bar.max, (Date.now() - started) / 500);
        if (bar.value >= bar.max) clearInterval(state.introTimer);
      }, 100);
    }
    if (e.stage === "negotiation") {
      $("negotiation-title").textContent = "Negotiation " + e.number + " of 2";
      answered();
    }
    if (e.stage === "questionnaire") {
      state.questionnaire = e.number;
      $("questionnaire-title").textContent = "About NICO in negotiation " + e.number;
      buildQuestionnaire();
    }
    if (e.stage === "debriefing") {
      $("debrief-group").textContent = e.group === "patient_high_arousal"
        ? "Patient and high-arousal: slow to lose its good mood, easily excited."
        : "Impatient and low-arousal: quick to lose its good mood, hard to excite.";
      $("debrief-order").textContent = e.order.join(", then ");
      $("debrief-id").textContent = e.id;
    }
    if (e.stage === "done" || e.stage === "interrupted") {
      Senses.close();
      sessionStorage.removeItem("affcore-page");
      sessionStorage.removeItem("affcore-spoken");
      if (state.source) state.source.close();
    }
    show(e.stage);
    sense();
  },
  devices(e) { devicesChanged(e); sense(); },
  say(e, seq) { say(e.text, e, seq); },
  face(e) {
    $("face").src = "/assets/face-" + encodeURIComponent(e.preset) + ".png";
    $("face").alt = "NICO's face: " + e.preset;
  },
  offer(e) { setOffer(e); },
  answered(e) {
    answered();
    $("negotiation-status").textContent = e.accepted ? "You accepted." : "You rejected the offer.";
  },
  watching() {
    $("negotiation-status").textContent = "NICO is listening: tell NICO why you rejected its offer.";
  },
  outcome(e) {
    answered();
    $("negotiation-status").textContent = e.accepted
      ? "Deal: you get " + e.points + " points."
      : "No deal this time: nobody gets any points.";
  },
  paused(e) { $("paused").hidden = !e.paused; },
};

function listen() {
  const source = new EventSource(withToken("/api/events?page=" + pageId));
  state.source = source;
  source.onmessage = message => {
    const event = JSON.parse(message.data);
    const handler = handlers[event.type];
    if (handler) handler(event, Number(message.lastEventId));
    if (event.t_ms) shown.push({ type: event.type, round: event.round, lag_ms: Date.now() - event.t_ms });
    if (state.recording && !Senses.opened) reopenSenses();
  };
  source.onerror = () => {
    // Closed for good (another participant's session, the study ended):
    // join again, which says why.
    if (source.readyState === EventSource.CLOSED && state.stage !== "done" && state.stage !== "interrupted") {
      setTimeout(join, 2000);
    }
  };
}

async function join() {
  try {
    await post("/api/join", { page: pageId });
    listen();
  } catch (error) {
    $("refused-reason").textContent = error.message;
    show("refused");
    setTimeout(join, 3000);
  }
}

async function buildQuestionnaire() {
  if (!state.items) {
    const response = await fetch(withToken("/api/questionnaire"));
    state.items = await response.json();
  }
  const form = $("questionnaire-form");
  form.replaceChildren();
  $("questionnaire-error").textContent = "";
  const scale = state.items.scale;
  for (const part of state.items.parts) {
    const heading = document.createElement("h2");
    heading.textContent = part.title;
    const instruction = document.createElement("p");
    instruction.textContent = part.instruction;
    form.append(heading, instruction);
    for (const item of part.items) {
      const set = document.createElement("fieldset");
      set.className = "item";
      const legend = document.createElement("legend");
      legend.textContent = item.prompt || (item.low + " – " + item.high);
      set.append(legend);
      const low = document.createElement("span");
      low.className = "anchor";
      low.textContent = item.low;
      set.append(low);
      for (let v = 1; v <= scale; v++) {
        const label = document.createElement("label");
        const input = document.createElement("input");
        input.type = "radio";
        input.name = item.key;
        input.value = String(v);
        input.setAttribute("aria-label", item.key + " " + v + " of " + scale);
        label.append(input, document.createTextNode(String(v)));
        set.append(label);
      }
      const high = document.createElement("span");
      high.className = "anchor";
      high.textContent = item.high;
      set.append(high);
      form.append(set);
    }
  }
  const first = form.querySelector("input");
  if (first) first.focus();
}

$("questionnaire-form").addEventListener("submit", async event => {
  event.preventDefault();
  const ratings = {};
  const missing = [];
  for (const part of state.items.parts) {
    for (const item of part.items) {
      const checked = document.querySelector('input[name="' + item.key + '"]:checked');
      if (checked) ratings[item.key] = Number(checked.value);
      else missing.push(item.prompt || item.low + " – " + item.high);
    }
  }
  if (missing.length) {
    $("questionnaire-error").textContent = "Please rate every item (" + missing.length + " left, first: " + missing[0] + ").";
    return;
  }
  try {
    await act({ type: "questionnaire", order: state.questionnaire, ratings });
  } catch (error) {
    $("questionnaire-error").textContent = error.message;
  }
});

async function answer(accept) {
  if (!state.waiting) return;
  answered();
  try {
    await act({ type: "answer", round: state.round, accept });
  } catch (error) {
    $("negotiation-status").textContent = error.message;
  }
}

$("accept").addEventListener("click", () => answer(true));
$("reject").addEventListener("click", () => answer(false));
document.addEventListener("keydown", event => {
  if (state.stage !== "negotiation" || event.ctrlKey || event.metaKey || event.altKey) return;
  if (event.key === "a" || event.key === "A") answer(true);
  if (event.key === "r" || event.key === "R") answer(false);
});
$("consent-go").addEventListener("click", async () => {
  const recording = $("consent-recording").checked;
  state.triedDevices = recording;
  const devices = recording ? await Senses.open() : undefined;
  act({ type: "consent", recording, devices }).catch(e => alert(e.message));
});
$("ready").addEventListener("click", () => act({ type: "ready" }).catch(e => alert(e.message)));
$("finish").addEventListener("click", () => act({ type: "finish" }).catch(e => alert(e.message)));

join();

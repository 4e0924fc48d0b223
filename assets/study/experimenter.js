// The experimenter's page: the engine's view as it changes, and the study's controls.
"use strict";

const key = new URLSearchParams(location.search).get("token") || "";
const $ = id => document.getElementById(id);
const fmt = pair => pair ? "(" + pair.map(v => v.toFixed(2)).join(", ") + ")" : "–";
const groupName = g => g === "patient_high_arousal" ? "Patient High-arousal" : "Impatient Low-arousal";

async function control(action) {
  const response = await fetch("/api/control?token=" + encodeURIComponent(key), {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ action }),
  });
  if (!response.ok) {
    const reply = await response.json().catch(() => ({}));
    $("status").textContent = action + ": " + (reply.error || response.statusText);
  }
}

function render(view) {
  $("scenario").textContent = view.scenario;
  $("status").textContent = view.ended ? "the study has ended"
    : view.paused ? "paused" : view.ticking ? "running: chunk " + view.chunk : "waiting";
  $("pause").disabled = view.paused || view.ended;
  $("resume").disabled = !view.paused || view.ended;
  $("abort").disabled = !view.current || view.ended;
  $("end").disabled = view.ended;
  $("group-ph").textContent = view.groups[0];
  $("group-il").textContent = view.groups[1];
  $("planned-ph").textContent = view.planned[0];
  $("planned-il").textContent = view.planned[1];
  const c = view.current;
  $("no-current").hidden = !!c;
  $("current").hidden = !c;
  if (c) {
    $("c-id").textContent = c.id + " (participant " + c.number + ")";
    $("c-group").textContent = groupName(c.group);
    $("c-order").textContent = c.order.join(", then ");
    $("c-stage").textContent = c.stage;
    $("c-robot").textContent = c.robot || "–";
    $("c-connected").textContent = c.connected ? "connected" : "disconnected (the clock waits)";
    const s = c.perception;
    $("c-senses").textContent = !c.perceiving && !s.camera && !s.microphone
      ? "not used" + (s.device_error ? " (" + s.device_error + ")" : "")
      : "camera " + (s.camera ? "on" : "off") + ", microphone " + (s.microphone ? "on" : "off") +
        (s.device_error ? " (" + s.device_error + ")" : "") + "; chunks " + s.chunks + ", faces " + s.faces +
        ", voiced " + s.voiced + ", perceived " + s.perceived + ", refused " + s.refused;
    $("c-face").textContent = fmt(s.face_affect) + (s.rms != null ? "; audio RMS " + s.rms.toFixed(3) : "");
    $("c-mood").textContent = fmt(c.mood);
    $("c-memory").textContent = fmt(c.memory);
    $("c-offers").textContent = c.offers.length ? c.offers.map(o => o.toFixed(0)).join(" → ") : "–";
  }
  const r = view.robot;
  $("robot").textContent = (r.sink ? "command sink: " + r.commands + " commands written"
    : r.sink_lost ? "the robot's command sink failed (" + r.sink_lost + "): the page is the robot"
    : "no command sink: the page is the robot")
    + "; speech " + r.speech + ", face " + r.face + ", head " + r.motion + ".";
  const body = $("participants");
  body.replaceChildren();
  for (const p of view.participants) {
    const row = document.createElement("tr");
    for (const v of [p.number, p.id, groupName(p.group), p.status, p.negotiations, p.questionnaires]) {
      const cell = document.createElement("td");
      cell.textContent = String(v);
      row.append(cell);
    }
    body.append(row);
  }
}

const source = new EventSource("/api/view/events?token=" + encodeURIComponent(key));
source.onmessage = message => render(JSON.parse(message.data));
source.onerror = () => {
  if (source.readyState === EventSource.CLOSED) $("status").textContent = "disconnected from the study";
};
$("pause").addEventListener("click", () => control("pause"));
$("resume").addEventListener("click", () => control("resume"));
$("abort").addEventListener("click", () => {
  if (confirm("End the current participant's session? What they did so far is kept, as interrupted.")) control("abort");
});
$("end").addEventListener("click", () => {
  if (confirm("End the study? The server stops.")) control("end");
});

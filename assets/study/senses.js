// The participant's camera and microphone, with consent only: every 500 ms
// while they are with the robot, the face in the camera's frame (face-api's
// tiny face detector and expression net, run here in the page, their
// weights served by the engine) and the chunk's audio go to the engine.
// Before that (the rules), the page only looks, so the participant sees
// whether NICO can see them and the models are warm (a first detection
// compiles the WebGL shaders, seconds on a slow machine).
"use strict";

const Senses = (() => {
  const CHUNK_MS = 500;
  const FACE_SIDE = 64;
  const CATEGORIES = ["neutral", "happy", "sad", "angry", "fearful", "disgusted", "surprised"];
  const s = {
    stream: null, video: null, audio: null, analyser: null, samples: null,
    models: null, timer: null, busy: false, chunk: 0, send: null, onStatus: null,
    devices: { camera: false, microphone: false, error: null },
  };

  function status(text) { if (s.onStatus) s.onStatus(text); }

  async function getMedia() {
    // Both, or whichever of the two the browser gives.
    const errors = [];
    for (const constraints of [{ video: true, audio: true }, { video: true }, { audio: true }]) {
      try {
        return { stream: await navigator.mediaDevices.getUserMedia(constraints), errors };
      } catch (error) {
        errors.push(error.name + ": " + error.message);
      }
    }
    return { stream: null, errors };
  }

  // Opens the camera and the microphone; says which it has.
  async function open() {
    if (s.stream) return s.devices;
    if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
      s.devices = { camera: false, microphone: false, error: "this browser gives no camera or microphone (it needs localhost or HTTPS)" };
      return s.devices;
    }
    const { stream, errors } = await getMedia();
    s.stream = stream;
    const video = stream ? stream.getVideoTracks() : [];
    const audio = stream ? stream.getAudioTracks() : [];
    s.devices = { camera: video.length > 0, microphone: audio.length > 0, error: errors.length ? errors[0] : null };
    if (video.length) {
      s.video = document.createElement("video");
      s.video.muted = true;
      s.video.playsInline = true;
      s.video.srcObject = new MediaStream(video);
      await s.video.play().catch(() => {});
      s.models = loadModels();
    }
    if (audio.length) {
      const context = new AudioContext();
      const source = context.createMediaStreamSource(new MediaStream(audio));
      s.analyser = context.createAnalyser();
      s.analyser.fftSize = 32768;
      source.connect(s.analyser);
      s.samples = new Float32Array(s.analyser.fftSize);
      s.audio = context;
      document.addEventListener("click", () => context.resume(), { once: true });
    }
    for (const track of [...video, ...audio]) {
      track.addEventListener("ended", () => {
        if (track.kind === "video") s.devices.camera = false;
        else s.devices.microphone = false;
        s.devices.error = track.kind + " ended (unplugged or stopped)";
        if (s.onDevices) s.onDevices(s.devices);
      });
    }
    return s.devices;
  }

  async function loadModels() {
    await faceapi.nets.tinyFaceDetector.loadFromUri("/assets");
    await faceapi.nets.faceExpressionNet.loadFromUri("/assets");
    return new faceapi.TinyFaceDetectorOptions({ inputSize: 224, scoreThreshold: 0.5 });
  }

  function base64(bytes) {
    let text = "";
    for (let i = 0; i < bytes.length; i += 0x8000) {
      text += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
    }
    return btoa(text);
  }

  // The microphone's last 500 ms as 16-bit samples.
  function audioChunk() {
    if (!s.analyser || !s.devices.microphone) return null;
    s.analyser.getFloatTimeDomainData(s.samples);
    const rate = s.audio.sampleRate;
    const n = Math.min(s.samples.length, Math.round(rate * CHUNK_MS / 1000));
    const tail = s.samples.subarray(s.samples.length - n);
    const pcm = new Int16Array(n);
    for (let i = 0; i < n; i++) pcm[i] = Math.max(-32768, Math.min(32767, Math.round(tail[i] * 32767)));
    return { rate: Math.round(rate), samples: base64(new Uint8Array(pcm.buffer)) };
  }

  // The camera's frame now, 320 pixels wide, as a JPEG (the recording's).
  function frameChunk() {
    if (!s.devices.camera || !s.video || !s.video.videoWidth) return null;
    const canvas = document.createElement("canvas");
    canvas.width = 320;
    canvas.height = Math.round(320 * s.video.videoHeight / s.video.videoWidth);
    canvas.getContext("2d").drawImage(s.video, 0, 0, canvas.width, canvas.height);
    return canvas.toDataURL("image/jpeg", 0.7).split(",")[1];
  }

  // The face in the camera's frame now, if there is one.
  async function faceChunk() {
    if (!s.models || !s.devices.camera || !s.video.videoWidth) return null;
    const options = await s.models;
    const found = await faceapi.detectSingleFace(s.video, options).withFaceExpressions();
    if (!found) return null;
    const w = s.video.videoWidth, h = s.video.videoHeight;
    const b = found.detection.box;
    const x = Math.max(0, b.x), y = Math.max(0, b.y);
    const bw = Math.min(w - x, b.width), bh = Math.min(h - y, b.height);
    if (bw <= 0 || bh <= 0) return null;
    const canvas = document.createElement("canvas");
    canvas.width = canvas.height = FACE_SIDE;
    const g = canvas.getContext("2d", { willReadFrequently: true });
    g.drawImage(s.video, x, y, bw, bh, 0, 0, FACE_SIDE, FACE_SIDE);
    const pixels = g.getImageData(0, 0, FACE_SIDE, FACE_SIDE);
    const d = pixels.data;
    for (let i = 0; i < d.length; i += 4) {
      const grey = Math.round(0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2]);
      d[i] = d[i + 1] = d[i + 2] = grey;
    }
    g.putImageData(pixels, 0, 0);
    const expressions = {};
    for (const c of CATEGORIES) expressions[c] = found.expressions[c] || 0;
    const clamp = v => Math.max(0, Math.min(1, v));
    return {
      score: clamp(found.detection.score),
      box: [clamp(x / w), clamp(y / h), clamp(bw / w), clamp(bh / h)],
      expressions,
      crop: canvas.toDataURL("image/png").split(",")[1],
    };
  }

  async function sample() {
    if (s.busy) return;
    s.busy = true;
    try {
      const send = s.send;
      const audio = audioChunk();
      const frame = send ? frameChunk() : null;
      const face = await faceChunk();
      // Paused while it looked (the stage changed, the camera went).
      if (!s.timer) return;
      status(face ? "NICO sees your face." : s.devices.camera ? "NICO cannot see your face: please face the camera." : "");
      if (!send) return;
      s.chunk += 1;
      await send({ chunk: s.chunk, face, audio, frame });
    } catch (error) {
      // A chunk refused or lost is a missing chunk; the next one goes on.
    } finally {
      s.busy = false;
    }
  }

  // Sends a chunk every 500 ms through `send` until paused.
  function run(send) {
    s.send = send;
    if (!s.timer && s.stream) s.timer = setInterval(sample, CHUNK_MS);
  }

  // Looks every 500 ms, sending nothing.
  function preview() {
    s.send = null;
    if (!s.timer && s.stream) s.timer = setInterval(sample, CHUNK_MS);
  }

  function pause() {
    clearInterval(s.timer);
    s.timer = null;
    s.send = null;
    status("");
  }

  function close() {
    pause();
    if (s.stream) for (const track of s.stream.getTracks()) track.stop();
    if (s.audio) s.audio.close();
    s.stream = null;
  }

  return {
    open, run, preview, pause, close,
    get opened() { return s.stream !== null; },
    // The open tracks (a test unplugs one by sending it `ended`).
    get tracks() { return s.stream ? s.stream.getTracks() : []; },
    set onStatus(f) { s.onStatus = f; },
    set onDevices(f) { s.onDevices = f; },
  };
})();

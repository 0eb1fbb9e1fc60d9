// Browser camera → the app: getUserMedia frames drawn to a canvas, sent as JPEG over a
// websocket to /ws/frames. One frame in flight at a time: the next is sent only after the
// app acknowledged the previous one (latest-frame-wins, never a queue).
"use strict";

(function () {
  const video = document.getElementById("video");
  const statusLine = document.getElementById("status");
  const startButton = document.getElementById("start");
  const stopButton = document.getElementById("stop");
  const fpsInput = document.getElementById("fps");
  const canvas = document.createElement("canvas");
  const context = canvas.getContext("2d");
  const params = new URLSearchParams(location.search);

  function showViewer(url) {
    document.getElementById("viewer-link").href = url;
    document.getElementById("viewer").src = url;
  }
  if (params.get("viewer")) {
    showViewer(params.get("viewer"));
  } else {
    // the app knows where its viser page is (its port may have been moved)
    fetch("/api/health").then((r) => r.json()).then((h) => showViewer(h.viewer_url))
      .catch(() => show("cannot reach the app's API"));
  }

  // fps: frames the app accepted per second (smoothed); rttMs: send → acknowledgement [ms]
  const stats = { sent: 0, accepted: 0, dropped: 0, error: "", fps: 0, rttMs: 0 };
  window.handsfreeCapture = stats;  // read by the browser tests
  let socket = null;
  let stream = null;
  let inFlight = false;
  let lastSent = 0;
  let lastAccepted = 0;
  let timer = null;
  const rateLine = document.getElementById("rate");

  function show(text) { statusLine.textContent = text; }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    socket = new WebSocket(`${scheme}://${location.host}/ws/frames`);
    socket.binaryType = "arraybuffer";
    socket.onopen = () => { inFlight = false; };
    socket.onmessage = (event) => {
      inFlight = false;
      const now = performance.now();
      const reply = JSON.parse(event.data);
      const rtt = now - lastSent;
      stats.rttMs = stats.rttMs ? 0.8 * stats.rttMs + 0.2 * rtt : rtt;
      if (reply.accepted) {
        stats.accepted += 1;
        if (lastAccepted) {
          const fps = 1000 / Math.max(now - lastAccepted, 1);
          stats.fps = stats.fps ? 0.9 * stats.fps + 0.1 * fps : fps;
        }
        lastAccepted = now;
      } else { stats.error = reply.error || ""; }
      rateLine.textContent =
        `delivered ${stats.fps.toFixed(1)} fps · round trip ${stats.rttMs.toFixed(0)} ms`;
      stats.dropped = reply.dropped || 0;
      show(reply.accepted
        ? `streaming: ${stats.accepted} frames accepted, ${stats.dropped} dropped`
        : `the app refused a frame: ${reply.error}`);
    };
    socket.onclose = () => {
      inFlight = false;
      if (stream) { show("connection to the app lost; retrying…"); setTimeout(connect, 1000); }
    };
  }

  function pump() {
    const minGap = 1000 / Math.max(1, Number(fpsInput.value) || 30);
    const now = performance.now();
    if (!stream || inFlight || !socket || socket.readyState !== WebSocket.OPEN) return;
    if (now - lastSent < minGap || video.videoWidth === 0) return;
    // assigning a canvas size reallocates it, even to the same size: only on a change
    if (canvas.width !== video.videoWidth) canvas.width = video.videoWidth;
    if (canvas.height !== video.videoHeight) canvas.height = video.videoHeight;
    context.drawImage(video, 0, 0);
    inFlight = true;
    lastSent = now;
    canvas.toBlob((blob) => {
      if (!blob || socket.readyState !== WebSocket.OPEN) { inFlight = false; return; }
      blob.arrayBuffer().then((buffer) => { socket.send(buffer); stats.sent += 1; });
    }, "image/jpeg", 0.85);
  }

  async function start() {
    try {
      stream = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 } });
    } catch (err) {
      show(`no camera: ${err.message}`);
      return;
    }
    video.srcObject = stream;
    startButton.disabled = true;
    stopButton.disabled = false;
    connect();
    timer = setInterval(pump, 5);
    show("camera on; connecting to the app…");
  }

  function stop() {
    if (timer) clearInterval(timer);
    if (stream) stream.getTracks().forEach((t) => t.stop());
    stream = null;
    if (socket) socket.close();
    startButton.disabled = false;
    stopButton.disabled = true;
    show("Camera off.");
  }

  startButton.addEventListener("click", start);
  stopButton.addEventListener("click", stop);
  if (params.get("autostart") === "1") start();
})();

// Browser camera → the app: each camera frame (requestVideoFrameCallback) is drawn to a
// canvas and encoded as JPEG; one frame is on its way to /ws/frames at a time, and while it
// is, only the newest encoded frame waits (each new one replaces it), sent the moment the
// app acknowledges. So frames leave exactly as fast as the app takes them, never queued.
// The readout shows the app's own figures: frames it accepted per second (counted from its
// acknowledgements), its processing rate and refused frames (from /api/state).
"use strict";

(function () {
  const video = document.getElementById("video");
  const statusLine = document.getElementById("status");
  const rateLine = document.getElementById("rate");
  const startButton = document.getElementById("start");
  const stopButton = document.getElementById("stop");
  const fpsInput = document.getElementById("fps");
  const viewer = document.getElementById("viewer");
  const preview = document.getElementById("preview");
  const canvas = document.createElement("canvas");
  const context = canvas.getContext("2d");
  const params = new URLSearchParams(location.search);
  const WINDOW_MS = 2000;     // accepted frames are counted over the last 2 s

  let viewerUrl = params.get("viewer") || "";
  function setViewerUrl(url) {
    viewerUrl = url;
    document.getElementById("viewer-link").href = url;
  }
  if (viewerUrl) {
    setViewerUrl(viewerUrl);
  } else {
    // the app knows where its viser page is (its port may have been moved)
    fetch("/api/health").then((r) => r.json()).then((h) => setViewerUrl(h.viewer_url))
      .catch(() => show("cannot reach the app's API"));
  }
  document.getElementById("show-viewer").addEventListener("click", (event) => {
    const showing = !viewer.hidden;
    viewer.hidden = showing;
    viewer.src = showing ? "about:blank" : viewerUrl;
    event.target.textContent = showing ? "Show the robot view here" : "Hide the robot view";
  });

  // fps: frames the app accepted per second over the last WINDOW_MS; rttMs: send → its
  // acknowledgement [ms] (smoothed); processedFps, dropped, replaced: the app's /api/state
  const stats = { sent: 0, accepted: 0, refusedHere: 0, dropped: 0, replaced: 0,
                  waitedOver: 0, error: "",
                  fps: 0, rttMs: 0, processedFps: 0, serverFrames: 0 };
  window.handsfreeCapture = stats;  // read by the browser tests
  let socket = null;
  let stream = null;
  let inFlight = false;       // a frame is on its way, not yet acknowledged
  let waiting = null;         // the newest encoded frame, sent at the next acknowledgement
  let encoding = false;
  let sentAt = 0;
  let lastEncode = 0;
  let streamStart = 0;
  let acceptedTimes = [];
  let timers = [];

  function show(text) { statusLine.textContent = text; }

  function send(blob) {
    inFlight = true;
    sentAt = performance.now();
    socket.send(blob);
    stats.sent += 1;
  }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    socket = new WebSocket(`${scheme}://${location.host}/ws/frames`);
    socket.binaryType = "arraybuffer";
    socket.onopen = () => { inFlight = false; };
    socket.onmessage = (event) => {
      const now = performance.now();
      inFlight = false;
      const reply = JSON.parse(event.data);
      const rtt = now - sentAt;
      stats.rttMs = stats.rttMs ? 0.8 * stats.rttMs + 0.2 * rtt : rtt;
      if (reply.accepted) {
        stats.accepted += 1;
        acceptedTimes.push(now);
      } else {
        stats.refusedHere += 1;
        stats.error = reply.error || "";
      }
      stats.dropped = reply.dropped || 0;
      show(reply.accepted
        ? `streaming: the app accepted ${stats.accepted} frames, refused ${stats.dropped}`
        : `the app refused a frame: ${reply.error}`);
      if (waiting && socket.readyState === WebSocket.OPEN) {
        const blob = waiting;
        waiting = null;
        send(blob);
      }
    };
    socket.onclose = () => {
      inFlight = false;
      waiting = null;
      if (stream) { show("connection to the app lost; retrying…"); setTimeout(connect, 1000); }
    };
  }

  function encodeNewest() {
    const minGap = 1000 / Math.max(1, Number(fpsInput.value) || 60);
    const now = performance.now();
    if (!stream || encoding || video.videoWidth === 0 || now - lastEncode < minGap) return;
    if (!socket || socket.readyState !== WebSocket.OPEN) return;
    // assigning a canvas size reallocates it, even to the same size: only on a change
    if (canvas.width !== video.videoWidth) canvas.width = video.videoWidth;
    if (canvas.height !== video.videoHeight) canvas.height = video.videoHeight;
    context.drawImage(video, 0, 0);
    encoding = true;
    lastEncode = now;
    canvas.toBlob((blob) => {
      encoding = false;
      if (!blob || !socket || socket.readyState !== WebSocket.OPEN) return;
      if (inFlight) {
        if (waiting) stats.waitedOver += 1;   // replaced by a newer frame before it left
        waiting = blob;
      } else {
        send(blob);
      }
    }, "image/jpeg", 0.85);
  }

  function onVideoFrame() {
    if (!stream) return;
    encodeNewest();
    video.requestVideoFrameCallback(onVideoFrame);
  }

  function refreshReadout() {
    const now = performance.now();
    acceptedTimes = acceptedTimes.filter((t) => now - t <= WINDOW_MS);
    const span = Math.min(WINDOW_MS, now - streamStart);
    stats.fps = stream && span > 0 ? acceptedTimes.length * 1000 / span : 0;
    rateLine.textContent = `server accepted ${stats.fps.toFixed(1)} fps · processed ` +
      `${stats.processedFps.toFixed(1)} fps · ${stats.dropped} refused · round trip ` +
      `${stats.rttMs.toFixed(0)} ms`;
  }

  function pollState() {
    fetch("/api/state").then((r) => r.json()).then((s) => {
      stats.processedFps = s.fps || 0;
      stats.dropped = s.source.dropped;
      stats.replaced = s.source.replaced;
      stats.serverFrames = s.source.frames;
    }).catch(() => {});
  }

  function refreshPreview() {
    preview.src = `/api/preview.jpg?width=320&t=${Date.now()}`;
  }
  preview.addEventListener("load", () => setTimeout(refreshPreview, 500));
  preview.addEventListener("error", () => setTimeout(refreshPreview, 1000));
  refreshPreview();

  async function start() {
    try {
      stream = await navigator.mediaDevices.getUserMedia(
        { video: { width: 640, height: 480, frameRate: { ideal: 30 } } });
    } catch (err) {
      show(`no camera: ${err.message}`);
      stream = null;
      return;
    }
    video.srcObject = stream;
    startButton.disabled = true;
    stopButton.disabled = false;
    streamStart = performance.now();
    acceptedTimes = [];
    connect();
    if ("requestVideoFrameCallback" in video) {
      video.requestVideoFrameCallback(onVideoFrame);
    } else {
      timers.push(setInterval(encodeNewest, 10));
    }
    timers.push(setInterval(refreshReadout, 250), setInterval(pollState, 1000));
    show("camera on; connecting to the app…");
  }

  function stop() {
    timers.forEach((t) => clearInterval(t));
    timers = [];
    if (stream) stream.getTracks().forEach((t) => t.stop());
    stream = null;
    waiting = null;
    if (socket) socket.close();
    startButton.disabled = false;
    stopButton.disabled = true;
    refreshReadout();
    show("Camera off.");
  }

  startButton.addEventListener("click", start);
  stopButton.addEventListener("click", stop);
  if (params.get("autostart") === "1") start();
})();

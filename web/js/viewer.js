// The 3D view: the session's viser page in an iframe, and the page's playback row — play /
// pause, reset, speed, "Frame" (point the camera at the whole system) and the state of
// the view's connection. viser's own panel is hidden inside the iframe (embedded-viewer.js):
// this row is the only set of controls.

import { el } from "./dom.js";

/** True when this browser can make a WebGL context (viser's client needs one). */
export function hasWebGL() {
  try {
    const canvas = document.createElement("canvas");
    return Boolean(canvas.getContext("webgl2") || canvas.getContext("webgl"));
  } catch {
    return false;
  }
}

/**
 * @typedef {"open" | "closed" | "scene"} ViewerEvent
 *   what embedded-viewer.js reports from inside the iframe: viser's websocket opened or
 *   closed, the scene has arrived
 * @typedef {{
 *   show: (session: {viewer_url: string}) => void,
 *   ready: Promise<void>,
 *   close: () => void,
 * }} Viewer
 */

/**
 * Put the viewer (or a message saying why there is none) into `box`. Returns null without
 * WebGL (then `box` holds the message and room for more below it); else a viewer whose
 * `show(session)` loads that session's view (again: a new iframe, after a restart),
 * whose `ready` resolves when the first scene has arrived, and which reports what the
 * iframe tells it to `onEvent` (only the current iframe's messages count).
 * @param {HTMLElement} box
 * @param {string} title
 * @param {{onEvent?: (event: ViewerEvent) => void}} [hooks]
 * @returns {Viewer | null}
 */
export function createViewer(box, title, { onEvent } = {}) {
  if (!hasWebGL()) {
    box.replaceChildren(
      el(
        "div",
        { class: "status error no-webgl", role: "status" },
        el("strong", { text: "No 3D view: " }),
        "this browser has no WebGL. The simulation still runs — the plots and numbers " +
          "below follow it — and here is a computed trajectory for the current settings " +
          "instead of the animation.",
      ),
    );
    return null;
  }
  /** @type {HTMLIFrameElement | null} */
  let frame = null;
  /** @type {() => void} */
  let resolveReady = () => {};
  const ready = new Promise((resolve) => {
    resolveReady = () => resolve(undefined);
  });
  /** @param {MessageEvent} event */
  const onMessage = (event) => {
    const data = event.data;
    if (!frame || event.source !== frame.contentWindow || data?.source !== "lagrangelab-viewer") {
      return;
    }
    if (data.event === "scene") resolveReady();
    onEvent?.(data.event);
  };
  addEventListener("message", onMessage);
  return {
    show(session) {
      frame = /** @type {HTMLIFrameElement} */ (
        el("iframe", {
          class: "viewer-frame",
          src: session.viewer_url,
          title: `3D view of the ${title}`,
          loading: "eager",
        })
      );
      box.replaceChildren(frame);
    },
    ready,
    close() {
      removeEventListener("message", onMessage);
    },
  };
}

/**
 * The playback row: play / pause, reset, speed, frame, and the connection state.
 * Every action goes through `patch` (the live column sends it to whichever session is
 * current, and notices a lost one); `onFrame` re-frames the view.
 * @param {HTMLElement} container
 * @param {{
 *   running: boolean,
 *   speed: number,
 *   patch: (body: object) => Promise<unknown>,
 *   onRunning?: (running: boolean) => void,
 *   onReset?: () => void,
 *   onSpeed?: (speed: number) => void,
 *   onFrame?: () => Promise<unknown>,
 *   onError: (err: Error) => void,
 * }} options
 * @returns {{setConnection: (state: "connected" | "connecting" | "reconnecting" | "lost",
 *   text?: string) => void, setRunning: (running: boolean) => void}}
 */
export function controls(container, options) {
  const { patch, onRunning, onReset, onSpeed, onFrame, onError } = options;
  let running = options.running;
  const play = el("button", { type: "button", id: "play", class: "primary" });
  const showPlay = () => {
    play.textContent = running ? "Pause" : "Play";
    play.setAttribute("aria-pressed", String(running));
  };
  showPlay();
  play.addEventListener("click", async () => {
    running = !running;
    showPlay();
    onRunning?.(running);
    try {
      await patch({ running });
    } catch (err) {
      onError(err);
    }
  });
  const reset = el("button", { type: "button", id: "reset", text: "Reset" });
  reset.addEventListener("click", async () => {
    try {
      await patch({ reset: true });
      onReset?.();
    } catch (err) {
      onError(err);
    }
  });
  const speed = /** @type {HTMLSelectElement} */ (el("select", { id: "speed" }));
  const speeds = [0.1, 0.25, 0.5, 1, 2, 4];
  if (!speeds.includes(options.speed)) speeds.push(options.speed); // from a share link
  for (const s of speeds.sort((a, b) => a - b)) {
    const option = el("option", { value: String(s), text: `${s}×` });
    if (s === options.speed) option.setAttribute("selected", "");
    speed.append(option);
  }
  speed.addEventListener("change", async () => {
    try {
      await patch({ speed: Number(speed.value) });
      onSpeed?.(Number(speed.value));
    } catch (err) {
      onError(err);
    }
  });
  const frame = el("button", {
    type: "button",
    id: "frame",
    text: "Frame",
    title: "Point the camera at the whole system",
  });
  frame.addEventListener("click", async () => {
    try {
      await onFrame?.();
    } catch (err) {
      onError(err);
    }
  });
  if (!onFrame) frame.hidden = true;
  const connection = el("span", {
    id: "connection",
    class: "connection",
    role: "status",
    "data-state": "connecting",
    text: "connecting…",
  });
  container.replaceChildren(
    play,
    reset,
    el("label", { for: "speed", class: "speed-label", text: "Speed" }),
    speed,
    frame,
    connection,
  );
  const LABELS = {
    connected: "● connected",
    connecting: "connecting…",
    reconnecting: "reconnecting…",
    lost: "○ not connected",
  };
  return {
    setConnection(state, text) {
      connection.dataset.state = state;
      connection.textContent = text || LABELS[state];
    },
    setRunning(value) {
      running = value;
      showPlay();
    },
  };
}

// The 3D view: the session's viser page in an iframe, and play / pause / reset / speed.

import { patchSession } from "./api.js";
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
 * Put the viewer (or a message saying why there is none) into `box`. Returns whether
 * the 3D view is there; without WebGL `box` holds the message and room for more below it.
 * @param {HTMLElement} box
 * @param {{viewer_url: string}} session
 * @param {string} title
 * @returns {boolean}
 */
export function showViewer(box, session, title) {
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
    return false;
  }
  box.replaceChildren(
    el("iframe", {
      class: "viewer-frame",
      src: session.viewer_url,
      title: `3D view of the ${title}`,
      loading: "eager",
    }),
  );
  return true;
}

/**
 * Play / pause, reset and speed buttons for a session.
 * @param {HTMLElement} container
 * @param {{id: string, running: boolean, speed: number}} session
 * @param {{onReset?: () => void, onSpeed?: (speed: number) => void,
 *   onError: (err: Error) => void}} hooks
 */
export function controls(container, session, { onReset, onSpeed, onError }) {
  let running = session.running;
  const play = el("button", { type: "button", id: "play", class: "primary" });
  const showPlay = () => {
    play.textContent = running ? "Pause" : "Play";
    play.setAttribute("aria-pressed", String(running));
  };
  showPlay();
  play.addEventListener("click", async () => {
    running = !running;
    showPlay();
    try {
      await patchSession(session.id, { running });
    } catch (err) {
      onError(err);
    }
  });
  const reset = el("button", { type: "button", id: "reset", text: "Reset" });
  reset.addEventListener("click", async () => {
    try {
      await patchSession(session.id, { reset: true });
      onReset?.();
    } catch (err) {
      onError(err);
    }
  });
  const speed = /** @type {HTMLSelectElement} */ (el("select", { id: "speed" }));
  const speeds = [0.1, 0.25, 0.5, 1, 2, 4];
  if (!speeds.includes(session.speed)) speeds.push(session.speed); // from a share link
  for (const s of speeds.sort((a, b) => a - b)) {
    const option = el("option", { value: String(s), text: `${s}×` });
    if (s === session.speed) option.setAttribute("selected", "");
    speed.append(option);
  }
  speed.addEventListener("change", async () => {
    try {
      await patchSession(session.id, { speed: Number(speed.value) });
      onSpeed?.(Number(speed.value));
    } catch (err) {
      onError(err);
    }
  });
  container.replaceChildren(
    play,
    reset,
    el("label", { for: "speed", class: "speed-label", text: "Speed" }),
    speed,
  );
}

// The "live" column of a system: the 3D view of a session, playback controls, one slider
// per parameter, input and initial coordinate, the plots and numbers that follow the
// session stream, and the share link. The system page and the lesson pages both mount it:
//
//   const live = await mountLive(root, system, { params, q0, shareBase });
//   live.session;   // the session the column drives (null if it could not start)
//   live.close();   // end the session and the stream
//
// The column's element ids (#viewer, #parameters, #param-m2, #plots, #numbers, …) are
// the page's: mount one live column per page.

import { ApiError, createSession, endSession, openStream, patchSession } from "./api.js";
import { el, throttle } from "./dom.js";
import { createNumbers } from "./numbers.js";
import { createPlots } from "./plots.js";
import { shareUrl } from "./share.js";
import { parameterSliders, slider } from "./sliders.js";
import { controls, showViewer } from "./viewer.js";

// Constant inputs: no range in the API (an input is not a parameter), so ± this in SI.
const INPUT_LIMIT = 20;
// Sliders send changes at most this often; the session applies each one live.
const PATCH_MS = 80;

/**
 * @typedef {{name: string, latex: string, unit: string, description?: string}} Coordinate
 * @typedef {{name: string, latex: string, unit: string, description?: string,
 *   default: number, min: number | null, max: number | null}} Parameter
 * @typedef {{id: string, title: string, coordinates: Coordinate[], parameters: Parameter[],
 *   inputs: {name: string, latex: string, unit: string}[]}} System
 * @typedef {{
 *   params?: Record<string, number>,
 *   q0?: number[] | null,
 *   qd0?: number[] | null,
 *   shareBase?: string,
 *   onError?: (where: string, err: Error) => void,
 * }} LiveOptions
 * @typedef {{session: any, close: () => void}} Live
 */

/** Range of an initial-state slider from the coordinate's unit. */
function coordinateRange(c) {
  if (c.unit === "rad") return [-Math.PI, Math.PI];
  if (c.unit === "m") return [-2, 2];
  return [-1, 1];
}

/** One collapsible panel of the column; `box` is where its widget goes. */
function panel(title, box, { open = true } = {}) {
  const details = el("details", { class: "panel" }, el("summary", { text: title }), box);
  if (open) details.setAttribute("open", "");
  return details;
}

/** An error box at the top of the column, for pages that pass no `onError`. */
function errorBox(root) {
  const box = el("div", { class: "status error", role: "alert", hidden: "" });
  root.prepend(box);
  return (where, err) => {
    box.hidden = false;
    box.replaceChildren(el("strong", { text: `${where}: ` }), err.message || String(err));
  };
}

/**
 * Build the live column inside `root` and start its session.
 *
 * `params` overrides the defaults (unknown names are the server's to refuse), `q0`/`qd0`
 * the initial state; `shareBase` is the URL the share link starts with (the page's own
 * address without its query, by default). Resolves once the session is up and the
 * stream is open; `root.dataset.ready` says so too, and `root.dataset.t` follows the
 * simulated time.
 * @param {HTMLElement} root
 * @param {System} system
 * @param {LiveOptions} [options]
 * @returns {Promise<Live>}
 */
export async function mountLive(root, system, options = {}) {
  const { q0: q0Given = null, qd0: qd0Given = null } = options;
  const shareBase = options.shareBase ?? `${location.origin}${location.pathname}`;
  const n = system.coordinates.length;
  /** @type {Record<string, number>} */
  const params = Object.fromEntries(system.parameters.map((p) => [p.name, p.default]));
  Object.assign(params, options.params || {});

  const boxes = {
    viewer: el(
      "div",
      { id: "viewer", class: "viewer" },
      el(
        "p",
        { class: "status loading" },
        el("span", { class: "spinner", "aria-hidden": "true" }),
        " Starting the 3D view…",
      ),
    ),
    controls: el("div", { id: "controls", class: "controls", role: "group", "aria-label": "Playback" }),
    warning: el("p", { id: "sim-warning", class: "warning", role: "status" }),
    parameters: el("div", { id: "parameters" }),
    inputs: el("div", { id: "inputs" }),
    state: el("div", { id: "initial-state" }),
    plots: el("div", { id: "plots" }),
    numbers: el("div", { id: "numbers" }),
    share: /** @type {HTMLAnchorElement} */ (el("a", { id: "share-link", href: "", text: "…" })),
  };
  root.setAttribute("aria-busy", "true");
  root.replaceChildren(
    boxes.viewer,
    boxes.controls,
    boxes.warning,
    panel("Parameters", boxes.parameters),
    panel("Inputs (constant)", boxes.inputs),
    panel("Initial state (restarts the motion)", boxes.state, { open: false }),
    panel("Plots", boxes.plots),
    panel("Numbers at the live state", boxes.numbers),
    el("p", { class: "share" }, "Link to this view: ", boxes.share),
  );
  const report = options.onError ?? errorBox(root);

  let session;
  try {
    session = await createSession({
      system: system.id,
      params: options.params || {},
      ...(q0Given ? { q0: q0Given } : {}),
      ...(qd0Given ? { qd0: qd0Given } : {}),
    });
  } catch (err) {
    report("Could not start the simulation", err);
    root.setAttribute("aria-busy", "false");
    return { session: null, close() {} };
  }
  root.dataset.session = session.id; // lets tests and tools find (and end) it
  const q0 = [...session.q0];
  const qd0 = [...session.qd0];

  showViewer(boxes.viewer, session, system.title);
  const plots = createPlots(boxes.plots, system.coordinates);
  const numbers = createNumbers(boxes.numbers, system.id);
  const onError = (err) => report("The simulation refused a change", err);
  controls(boxes.controls, session, { onReset: () => plots.clear(), onError });

  const updateShare = () => {
    const url = shareUrl(shareBase, system.parameters, params, q0, qd0);
    boxes.share.href = url;
    boxes.share.textContent = url;
  };
  updateShare();

  // Several slider moves inside one interval are merged into one PATCH.
  /** @type {Record<string, number>} */
  let changed = {};
  const sendParams = throttle(() => {
    const body = changed;
    changed = {};
    patchSession(session.id, { params: body }).catch(onError);
  }, PATCH_MS);
  parameterSliders(boxes.parameters, system.parameters, params, (name, value) => {
    params[name] = value;
    changed[name] = value;
    plots.restartDrift();
    updateShare();
    sendParams();
  });

  const inputs = system.inputs.map(() => 0);
  const sendInput = throttle(() => {
    const zero = inputs.every((u) => u === 0);
    patchSession(session.id, {
      input: zero ? { type: "none" } : { type: "constant", values: inputs },
    }).catch(onError);
  }, PATCH_MS);
  boxes.inputs.replaceChildren(
    ...system.inputs.map(
      (u, i) =>
        slider(
          { ...u, min: -INPUT_LIMIT, max: INPUT_LIMIT, step: 0.1, value: 0 },
          "input",
          (_, value) => {
            inputs[i] = value;
            plots.restartDrift();
            sendInput();
          },
        ).element,
    ),
  );
  if (!system.inputs.length) boxes.inputs.append(el("p", { class: "muted", text: "No inputs." }));

  // Initial state: dimensionless coordinates (the free body's quaternion) keep the
  // server's value, since a slider per component would break its unit length.
  const sendState = throttle(() => {
    patchSession(session.id, { q0, qd0 }).catch(onError);
  }, PATCH_MS);
  system.coordinates.forEach((c, i) => {
    if (c.unit === "-") return;
    const [min, max] = coordinateRange(c);
    const s = slider(
      { ...c, latex: `${c.latex}(0)`, min, max, value: q0[i] },
      "q0",
      (_, value) => {
        q0[i] = value;
        updateShare();
        sendState();
      },
    );
    boxes.state.append(s.element);
  });
  // q̇(0) only where q̇ is dq/dt (not the free body's twist, which has its own length)
  if (qd0.length === n) {
    system.coordinates.forEach((c, i) => {
      const unit = c.unit === "-" || !c.unit ? "1/s" : `${c.unit}/s`;
      const s = slider(
        { ...c, unit, latex: `\\dot{${c.latex}}(0)`, min: -5, max: 5, value: qd0[i] },
        "qd0",
        (_, value) => {
          qd0[i] = value;
          updateShare();
          sendState();
        },
      );
      boxes.state.append(s.element);
    });
  }

  const stream = openStream(
    session.stream_url,
    (state) => {
      plots.push(state);
      numbers.update(state, params);
      root.dataset.t = String(state.t);
      if (state.warning) boxes.warning.textContent = state.warning;
    },
    (event) => {
      if (event.code === 4404) report("The simulation ended", new ApiError("session expired", 404));
    },
  );
  let closed = false;
  const close = () => {
    if (closed) return;
    closed = true;
    removeEventListener("pagehide", close);
    stream.close();
    endSession(session.id);
  };
  addEventListener("pagehide", close);
  root.setAttribute("aria-busy", "false");
  root.dataset.ready = "true";
  return { session, close };
}

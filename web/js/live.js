// The "live" column of a system: the 3D view of a session, playback controls, one slider
// per parameter, input and initial coordinate, the plots and numbers that follow the
// session stream, the equations with the numbers in, the regressor, and the share link.
// The system page and the lesson pages both mount it:
//
//   const live = await mountLive(root, system, { params, q0, input, speed, shareBase });
//   live.session;   // the session the column drives (null if it could not start; a new
//                   //  one after the server lost it: recovery.js)
//   await live.started; // the 3D view has its scene (or has been given long enough)
//   live.close();   // end the session and the stream
//
// Without WebGL, or when no session can be started, the column still works: a trajectory
// computed by POST /simulate for the current settings is plotted in place of the 3D view
// (and recomputed when a slider moves), and the column says so.
//
// The column's element ids (#viewer, #parameters, #param-m2, #plots, #numbers, …) are
// the page's: mount one live column per page.

import {
  ApiError,
  createSession,
  endSession,
  frameViewer,
  getDerivation,
  getSession,
  openStream,
  patchSession,
  postSimulate,
} from "./api.js";
import { el, formatNumber, throttle } from "./dom.js";
import { createNumbers } from "./numbers.js";
import { createPlots } from "./plots.js";
import { createRegressor } from "./regressor.js";
import { shareUrl } from "./share.js";
import { parameterSliders, slider } from "./sliders.js";
import { createRecovery, sessionGone } from "./recovery.js";
import { createSubstituted } from "./substituted.js";
import { controls, createViewer } from "./viewer.js";

// The column's own styles (a page may link them itself to avoid a flash of plain layout).
const STYLES = "/static/css/live.css";
// Sliders send changes at most this often; the session applies each one live.
const PATCH_MS = 80;
// The computed trajectory (no 3D view): this long, this many samples, redone at most
// this often while a slider moves.
const COMPUTED = { duration: 10, dt: 1e-3, samples: 600 };
const COMPUTE_MS = 300;
// The longest the column holds back its heavier parts for the 3D view to start (ms).
const STARTUP_MS = 6000;
/** What the page says when the server closes the stream on its way down (code 1012). */
const SERVER_RESTARTING = "The server is restarting; reconnecting…";

/**
 * @typedef {import("./api.js").System} System
 * @typedef {System["coordinates"][number]} Coordinate
 * @typedef {{
 *   params?: Record<string, number>,
 *   q0?: number[] | null,
 *   qd0?: number[] | null,
 *   input?: number[] | null,
 *   controller?: ({type: string} & Record<string, unknown>) | null,
 *   speed?: number | null,
 *   shareBase?: string,
 *   derivation?: object | Promise<object>,
 *   onError?: (where: string, err: Error) => void,
 * }} LiveOptions
 * @typedef {{session: any, viewing: boolean, started: Promise<unknown>, close: () => void}} Live
 */

/** Range of an initial-state slider from the coordinate's unit. */
function coordinateRange(c) {
  if (c.unit === "rad") return [-Math.PI, Math.PI];
  if (c.unit === "m") return [-2, 2];
  return [-1, 1];
}

/** A round slider step giving about 200 positions over `span`: 0.1, 0.2, 0.5, 1, … */
function niceStep(span) {
  const raw = span / 200;
  const decade = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((k) => k * decade).find((s) => s >= raw * (1 - 1e-9)) ?? raw;
}

/**
 * The state a simulation starts from when no session says it: zeros, and the identity
 * for a unit quaternion (four dimensionless coordinates, the free body's (qw, qx, qy, qz)),
 * whose twist then has one component fewer than the coordinates.
 * @param {Coordinate[]} coordinates
 */
function restState(coordinates) {
  const q = coordinates.map(() => 0);
  const quaternion = coordinates.filter((c) => c.unit === "-").length === 4;
  if (quaternion) q[coordinates.findIndex((c) => c.unit === "-")] = 1;
  return { q, qd: Array(coordinates.length - (quaternion ? 1 : 0)).fill(0) };
}

function linkStyles() {
  if (document.querySelector(`link[rel="stylesheet"][href="${STYLES}"]`)) return;
  document.head.append(el("link", { rel: "stylesheet", href: STYLES }));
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
 * the initial state, `input` the constant inputs u (one per `system.inputs`), `speed` the
 * time scale; `shareBase` is the URL the share link starts with (the page's own address
 * without its query, by default); `derivation` (or a promise of it) saves fetching it
 * again for the regressor view. Resolves once the session is up and its stream open (or
 * the computed trajectory asked for); `root.dataset.ready` says so too, `root.dataset.t`
 * follows the simulated time and `root.dataset.computed` the computed trajectory's end.
 * @param {HTMLElement} root
 * @param {System} system
 * @param {LiveOptions} [options]
 * @returns {Promise<Live>}
 */
export async function mountLive(root, system, options = {}) {
  linkStyles();
  const shareBase = options.shareBase ?? `${location.origin}${location.pathname}`;
  const m = system.inputs.length;
  /** @type {Record<string, number>} */
  const params = Object.fromEntries(system.parameters.map((p) => [p.name, p.default]));
  Object.assign(params, options.params || {});
  const inputs = options.input?.length === m ? [...options.input] : system.inputs.map(() => 0);
  let speed = options.speed ?? 1;
  const inputBody = () =>
    inputs.every((u) => u === 0) ? { type: "none" } : { type: "constant", values: [...inputs] };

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
    substituted: el("div", { id: "substituted" }),
    regressor: el("div", { id: "regressor" }, el("p", { class: "muted", text: "Deriving…" })),
    share: /** @type {HTMLAnchorElement} */ (el("a", { id: "share-link", href: "", text: "…" })),
  };
  root.setAttribute("aria-busy", "true");
  root.replaceChildren(
    boxes.viewer,
    boxes.controls,
    boxes.warning,
    panel("Parameters", boxes.parameters),
    panel(m && !options.controller ? "Inputs (constant)" : "Inputs", boxes.inputs),
    panel("Initial state (restarts the motion)", boxes.state, { open: false }),
    panel("Plots", boxes.plots),
    panel("Numbers at the live state", boxes.numbers),
    panel("The equations with the numbers in", boxes.substituted),
    panel("Regressor: τ = Y(q, q̇, q̈) θ", boxes.regressor, { open: false }),
    el("p", { class: "share" }, "Link to this view: ", boxes.share),
  );
  const report = options.onError ?? errorBox(root);

  const status = el("p", { id: "live-status", class: "live-status", role: "status", hidden: "" });
  boxes.controls.after(status);
  const say = (/** @type {string} */ text, kind = "note") => {
    status.hidden = !text;
    status.textContent = text;
    status.dataset.kind = kind;
  };

  // --- the session first: the 3D view takes longest to start ---------------------------
  // What the page knows of the simulation, enough to start it again if the server loses
  // it (recovery.js): the settings here, and the last state the stream sent.
  let running = true;
  /** @type {{t: number, q: number[], qd: number[]} | null} */
  let lastState = null;
  // the lesson's controller (LQR, PD + gravity) drives the inputs until a slider moves
  const controller = options.controller || null;
  let controlled = Boolean(controller);
  const inputNow = () => (controlled && controller ? controller : inputBody());
  /** @type {any} */
  let session = null;
  /** @type {Error | null} */
  let noSession = null;
  try {
    session = await createSession({
      system: system.id,
      params: options.params || {},
      ...(options.q0 ? { q0: options.q0 } : {}),
      ...(options.qd0 ? { qd0: options.qd0 } : {}),
      // a lesson's controller runs from the first step (no fall before it is set)
      ...(controller || (m && inputs.some((u) => u !== 0)) ? { input: inputNow() } : {}),
      speed,
    });
  } catch (err) {
    noSession = err;
  }
  const rest = restState(system.coordinates);
  const q0 = session ? [...session.q0] : options.q0 ? [...options.q0] : rest.q;
  const qd0 = session ? [...session.qd0] : options.qd0 ? [...options.qd0] : rest.qd;
  if (session) root.dataset.session = session.id; // lets tests and tools find (and end) it

  /** @type {ReturnType<typeof controls> | null} */
  let row = null;
  /** @type {ReturnType<typeof createRecovery> | null} */
  let recovery = null;
  let viewerOpen = false;
  const viewer =
    session === null
      ? null
      : createViewer(boxes.viewer, system.title, {
          onEvent: (event) => {
            if (event === "open" && !recovery?.busy) row?.setConnection("connected");
            if (event === "closed") {
              viewerOpen = false;
              row?.setConnection("lost");
              recovery?.lost("viewer");
            }
            if (event === "open") viewerOpen = true;
          },
        });
  viewer?.show(session);
  const live = viewer !== null;
  // Until the view has its scene (or a few seconds have passed), the column holds back
  // its plots and running numbers: the same-origin iframe's start-up (viser parsing,
  // building the scene) runs on the page's one thread too, and redrawing the plots at
  // 60 Hz competes with it. The equations are never held back (see renderSteps).
  const started = viewer
    ? Promise.race([viewer.ready, new Promise((resolve) => setTimeout(resolve, STARTUP_MS))])
    : Promise.resolve();
  let warm = !viewer;
  started.then(() => {
    warm = true;
    root.dataset.started = String(Math.round(performance.now()));
  });

  // --- the substituted equations and the regressor (they need no session) ---------------
  /** @type {ReturnType<typeof createRegressor> | null} */
  let regressor = null;
  let lastAnswer = null;
  const substituted = createSubstituted(boxes.substituted, system.id, {
    onAnswer: (answer) => {
      lastAnswer = answer;
      regressor?.update(answer);
    },
  });
  // equations are typeset at once, never held back for the 3D view (the plots and the
  // numbers below are; they move anyway)
  const substitute = () => substituted.update(params);
  substitute();
  Promise.resolve(options.derivation ?? getDerivation(system.id))
    .then((derivation) => {
      regressor = createRegressor(boxes.regressor, /** @type {any} */ (derivation));
      if (lastAnswer) regressor.update(lastAnswer);
    })
    .catch((err) => {
      boxes.regressor.replaceChildren(el("p", { class: "muted", text: `Unavailable: ${err.message}` }));
    });

  const plots = createPlots(boxes.plots, system.coordinates, { inputs: m > 0 });
  const numbers = createNumbers(boxes.numbers, system.id);
  const onError = (err) => report("The simulation refused a change", err);
  /**
   * A change for the current session. A 404 or 502 (the session is gone) or no answer (the
   * server is away) starts the recovery instead of reporting an error: the change is in
   * the page's record already, and the new session gets it.
   * @param {object} body
   */
  const patch = async (body) => {
    if (!session) return null;
    try {
      const state = await patchSession(session.id, body);
      // the answer is the state after the change: what a restart would carry on from,
      // should the stream not deliver it first
      if (state?.id === session.id) lastState = { t: state.t, q: state.q, qd: state.qd };
      return state;
    } catch (err) {
      // 502, 503, 504: the router in front of the workers found the session's worker
      // down (or too busy to answer)
      if (recovery && err instanceof ApiError && (sessionGone(err) || [0, 503, 504].includes(err.status))) {
        recovery.lost(sessionGone(err) ? "gone" : "network");
        return null;
      }
      throw err;
    }
  };

  // --- the computed trajectory, where there is no 3D view -------------------------------
  /** @type {(() => void) | null} */
  let recompute = null;
  /** @type {ReturnType<typeof createPlots> | null} */
  let computed = null;
  if (!live) {
    const note = el("p", { class: "muted computed-note", id: "computed-note" });
    const figure = el("div", { class: "computed", id: "computed" });
    if (!session) {
      boxes.viewer.replaceChildren(
        el(
          "div",
          { class: "status error no-webgl no-session", role: "status" },
          el("strong", { text: "No live simulation: " }),
          `${noSession?.message || "the session could not start"}. Below: a computed ` +
            "trajectory for the current settings (recomputed when a slider moves).",
        ),
      );
      boxes.controls.hidden = true;
      boxes.plots.replaceChildren(
        el("p", { class: "muted", text: "No live simulation: see the computed trajectory above." }),
      );
    }
    boxes.viewer.append(note, figure);
    computed = createPlots(figure, system.coordinates, { prefix: "computed-", inputs: m > 0 });
    let ask = 0;
    recompute = throttle(async () => {
      const mine = ++ask;
      note.textContent = `Computing ${COMPUTED.duration} s of motion…`;
      try {
        const tr = await postSimulate(system.id, {
          params: { ...params },
          q0,
          qd0,
          ...COMPUTED,
          input: controlled && controller ? controller : inputBody(),
        });
        if (mine !== ask) return;
        computed.load(tr);
        const end = tr.t[tr.t.length - 1];
        note.textContent =
          `Computed trajectory: ${end.toFixed(1)} s from the initial state, RK4 at ` +
          `${tr.dt * 1e3} ms` + (tr.warning ? ` — ${tr.warning}` : "");
        root.dataset.computed = String(end);
        if (!session) numbers.update({ q: q0, qd: qd0 }, params);
      } catch (err) {
        if (mine === ask) note.textContent = `No computed trajectory: ${err.message}`;
      }
    }, COMPUTE_MS);
    recompute();
  }

  const updateShare = () => {
    const url = shareUrl(shareBase, system.parameters, params, q0, qd0, {
      input: inputs,
      speed,
      rest: rest.q,
    });
    boxes.share.href = url;
    boxes.share.textContent = url;
  };
  updateShare();
  if (session) {
    running = session.running;
    row = controls(boxes.controls, {
      running,
      speed,
      patch,
      onRunning: (r) => {
        running = r;
      },
      onReset: () => {
        lastState = null; // a new session would start from q0, as this one now does
        plots.clear();
      },
      onSpeed: (s) => {
        speed = s;
        updateShare();
      },
      onFrame: live ? () => session && frameViewer(session.id) : undefined,
      onError,
    });
  }

  // --- sliders --------------------------------------------------------------------------
  // Several slider moves inside one interval are merged into one PATCH.
  /** @type {Record<string, number>} */
  let changed = {};
  const sendParams = throttle(() => {
    const body = changed;
    changed = {};
    patch({ params: body }).catch(onError);
  }, PATCH_MS);
  parameterSliders(boxes.parameters, system.parameters, params, (name, value) => {
    params[name] = value;
    changed[name] = value;
    updateShare();
    sendParams();
    substitute();
    recompute?.();
  });

  // With a lesson's controller on, moving an input slider hands the inputs to the sliders;
  // the button gives them back to the controller.
  const controllerNote = el("p", { class: "muted controller-note", role: "status" });
  // what the controller applies now (the sliders show constant values, not these)
  const controllerNow = el("p", { class: "controller-now", "aria-live": "off" });
  const controllerButton = el("button", { type: "button", class: "secondary" });
  const showController = () => {
    controllerNote.textContent = controlled
      ? `The lesson's controller (${controller?.type}) sets the inputs; moving a slider takes over.`
      : `The sliders set the inputs; the lesson's controller (${controller?.type}) is off.`;
    controllerButton.textContent = "Use the lesson's controller";
    controllerButton.hidden = controlled;
    controllerNow.hidden = !controlled;
  };
  const showControllerInputs = throttle(
    /** @param {number[] | undefined} u */
    (u) => {
      if (!controller || !controlled || !u) return;
      const parts = system.inputs.map(
        // round-off of a zero torque (1e-28) reads as 0
        (inp, i) => `${inp.name} = ${formatNumber(Math.abs(u[i] ?? 0) < 1e-9 ? 0 : u[i])}${inp.unit ? ` ${inp.unit}` : ""}`,
      );
      controllerNow.textContent = `It applies now: ${parts.join(", ")}`;
    },
    250,
  );
  const sendInput = throttle(() => {
    patch({ input: inputBody() }).catch(onError);
  }, PATCH_MS);
  const inputSliders = system.inputs.map((u, i) => {
    const min = u.min ?? -20;
    const max = u.max ?? 20;
    return slider(
      { ...u, min, max, step: niceStep(max - min), value: inputs[i] },
      "input",
      (_, value) => {
        inputs[i] = value;
        if (controlled) {
          controlled = false;
          showController();
        }
        plots.restartDrift();
        updateShare();
        sendInput();
        recompute?.();
      },
    );
  });
  boxes.inputs.replaceChildren(...inputSliders.map((s) => s.element));
  if (controller) {
    controllerButton.addEventListener("click", () => {
      inputs.fill(0);
      inputSliders.forEach((s) => s.set(0));
      controlled = true;
      showController();
      plots.restartDrift();
      updateShare();
      patch({ input: controller }).catch(onError);
      recompute?.();
    });
    showController();
    boxes.inputs.prepend(controllerNote, controllerNow, controllerButton);
  }
  if (!m) boxes.inputs.append(el("p", { class: "muted", text: "No inputs." }));

  // Initial state: dimensionless coordinates (the free body's quaternion) keep the
  // server's value, since a slider per component would break its unit length.
  const sendState = throttle(() => {
    patch({ q0, qd0 }).catch(onError);
  }, PATCH_MS);
  const onState = () => {
    lastState = null; // the motion restarts from (q0, q̇0)
    updateShare();
    sendState();
    recompute?.();
  };
  system.coordinates.forEach((c, i) => {
    if (c.unit === "-") return;
    const [min, max] = coordinateRange(c);
    const s = slider({ ...c, latex: `${c.latex}(0)`, min, max, value: q0[i] }, "q0", (_, value) => {
      q0[i] = value;
      onState();
    });
    boxes.state.append(s.element);
  });
  // q̇(0) only where q̇ is dq/dt (not the free body's twist, which has its own length)
  if (qd0.length === system.coordinates.length) {
    system.coordinates.forEach((c, i) => {
      const unit = c.unit === "-" || !c.unit ? "1/s" : `${c.unit}/s`;
      const s = slider(
        { ...c, unit, latex: `\\dot{${c.latex}}(0)`, min: -5, max: 5, value: qd0[i] },
        "qd0",
        (_, value) => {
          qd0[i] = value;
          onState();
        },
      );
      boxes.state.append(s.element);
    });
  }

  // --- the stream, and the recovery of a lost session -------------------------------------
  /** @type {WebSocket | null} */
  let stream = null;
  const onStreamState = (/** @type {any} */ state) => {
    lastState = { t: state.t, q: state.q, qd: state.qd };
    root.dataset.t = String(state.t);
    if (state.warning) boxes.warning.textContent = state.warning;
    if (!warm) return; // the view is starting (see `started`)
    plots.push(state);
    numbers.update(state, params);
    showControllerInputs(state.u);
  };
  const openTheStream = () => {
    const mine = openStream(session.stream_url, onStreamState, (/** @type {CloseEvent} */ event) => {
      if (stream !== mine || closed) return; // replaced, or the page closed it
      stream = null;
      recovery?.lost(event.code === 4404 ? "gone" : "stream");
      // 1012 "service restart": the server is draining on its way down (whichever of the
      // stream and the 3D view noticed first, the page says why)
      if (event.code === 1012 && recovery?.busy) say(SERVER_RESTARTING, "reconnecting");
    });
    stream = mine;
  };
  /** The body of a new session that carries on from where the lost one was. */
  const sessionBody = () => ({
    system: system.id,
    params: { ...params },
    q0,
    qd0,
    ...(m ? { input: inputNow() } : {}),
    speed,
    running,
    ...(lastState ? { resume: lastState } : {}),
  });
  let restarts = 0;
  if (session) {
    openTheStream();
    recovery = createRecovery({
      probe: async () => {
        try {
          await getSession(session.id);
          return "alive";
        } catch (err) {
          if (err instanceof ApiError && sessionGone(err)) return "gone";
          throw err;
        }
      },
      restart: async () => {
        const fresh = await createSession(sessionBody());
        const old = stream;
        session = fresh;
        stream = null;
        old?.close();
        root.dataset.session = fresh.id;
        root.dataset.restarts = String(++restarts);
        openTheStream();
        viewer?.show(fresh);
      },
      reconnect: async () => {
        if (!stream) openTheStream();
        if (viewer && !viewerOpen) viewer.show(session);
      },
      onStatus: (kind, text, reason) => {
        if (reason) root.dataset.lost = reason; // what noticed it (for tests and tools)
        if (kind === "reconnecting") row?.setConnection("reconnecting");
        if (kind === "reconnected") row?.setConnection(viewerOpen || !viewer ? "connected" : "lost");
        if (kind === "failed") row?.setConnection("lost");
        say(text, kind);
      },
    });
  }
  let closed = false;
  const close = () => {
    if (closed) return;
    closed = true;
    removeEventListener("pagehide", close);
    recovery?.stop();
    viewer?.close();
    stream?.close();
    if (session) endSession(session.id);
    plots.destroy();
    computed?.destroy();
  };
  addEventListener("pagehide", close);
  root.setAttribute("aria-busy", "false");
  root.dataset.ready = "true";
  return {
    get session() {
      return session;
    },
    /** Whether the 3D view shows the session now (connected, with WebGL). */
    get viewing() {
      return viewerOpen;
    },
    started,
    close,
  };
}

// The page of one built-in system (/systems/{id}): derivation on the left; the live
// session (3D view, controls, sliders, plots, numbers) on the right. This module only
// wires the widgets together; each widget lives in its own module.

import {
  ApiError,
  createSession,
  endSession,
  getDerivation,
  getSystem,
  openStream,
  patchSession,
} from "./api.js";
import { renderChecks, renderSteps } from "./derivation.js";
import { el, throttle } from "./dom.js";
import { createNumbers } from "./numbers.js";
import { createPlots } from "./plots.js";
import { readShared, shareUrl } from "./share.js";
import { parameterSliders, slider } from "./sliders.js";
import { controls, showViewer } from "./viewer.js";

// Constant inputs: no range in the API (an input is not a parameter), so ± this in SI.
const INPUT_LIMIT = 20;
// Sliders send changes at most this often; the session applies each one live.
const PATCH_MS = 80;

const $ = (id) => /** @type {HTMLElement} */ (document.getElementById(id));

function systemIdFromPath() {
  const parts = location.pathname.split("/").filter(Boolean);
  return decodeURIComponent(parts[parts.length - 1] || "");
}

function fail(where, err) {
  const box = $("page-status");
  box.hidden = false;
  box.className = "status error";
  box.setAttribute("role", "alert");
  box.replaceChildren(el("strong", { text: `${where}: ` }), err.message || String(err));
}

/** Range of an initial-state slider from the coordinate's unit. */
function coordinateRange(c) {
  if (c.unit === "rad") return [-Math.PI, Math.PI];
  if (c.unit === "m") return [-2, 2];
  return [-1, 1];
}

async function main() {
  const id = systemIdFromPath();
  const derivationBox = $("derivation");
  // Both requests start at once: the derivation does not need the system description.
  const systemP = getSystem(id);
  const derivationP = getDerivation(id);

  let system;
  try {
    system = await systemP;
  } catch (err) {
    fail("Could not load the system", err);
    return;
  }
  document.title = `${system.title} · Lagrange Lab`;
  $("system-title").textContent = system.title;
  $("system-description").textContent = system.description || "";
  $("system-source").textContent = system.source || "";

  derivationP
    .then((derivation) => {
      renderSteps(derivationBox, derivation);
      renderChecks($("checks"), derivation.checks);
      derivationBox.setAttribute("aria-busy", "false");
      // a hook for tests and for measuring: when equations became visible
      document.body.dataset.equations = String(Math.round(performance.now()));
    })
    .catch((err) => fail("Could not load the derivation", err));

  const n = system.coordinates.length;
  const shared = readShared(location.search, system.parameters, n);
  /** @type {Record<string, number>} */
  const params = Object.fromEntries(system.parameters.map((p) => [p.name, p.default]));
  Object.assign(params, shared.params);

  let session;
  try {
    session = await createSession({
      system: id,
      params: shared.params,
      ...(shared.q0 ? { q0: shared.q0 } : {}),
      ...(shared.qd0 ? { qd0: shared.qd0 } : {}),
    });
  } catch (err) {
    fail("Could not start the simulation", err);
    return;
  }
  addEventListener("pagehide", () => endSession(session.id));
  document.body.dataset.session = session.id; // lets tests and tools find (and end) it
  const q0 = [...session.q0];
  const qd0 = [...session.qd0];

  showViewer($("viewer"), session, system.title);
  const plots = createPlots($("plots"), system.coordinates);
  const numbers = createNumbers($("numbers"), id);
  const onError = (err) => fail("The simulation refused a change", err);
  controls($("controls"), session, { onReset: () => plots.clear(), onError });

  const share = /** @type {HTMLAnchorElement} */ ($("share-link"));
  const updateShare = () => {
    const url = shareUrl(location, system.parameters, params, q0, qd0);
    share.href = url;
    share.textContent = url;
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
  parameterSliders($("parameters"), system.parameters, params, (name, value) => {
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
  const inputBox = $("inputs");
  inputBox.replaceChildren(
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
  if (!system.inputs.length) inputBox.append(el("p", { class: "muted", text: "No inputs." }));

  // Initial state: dimensionless coordinates (the free body's quaternion) keep the
  // server's value, since a slider per component would break its unit length.
  const sendState = throttle(() => {
    patchSession(session.id, { q0, qd0 }).catch(onError);
  }, PATCH_MS);
  const stateBox = $("initial-state");
  stateBox.replaceChildren();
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
    stateBox.append(s.element);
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
      stateBox.append(s.element);
    });
  }

  const live = $("live");
  const stream = openStream(
    session.stream_url,
    (state) => {
      plots.push(state);
      numbers.update(state, params);
      live.dataset.t = String(state.t);
      if (state.warning) $("sim-warning").textContent = state.warning;
    },
    (event) => {
      if (event.code === 4404) fail("The simulation ended", new ApiError("session expired", 404));
    },
  );
  addEventListener("pagehide", () => stream.close());
  $("page-status").hidden = true;
  live.setAttribute("aria-busy", "false");
  document.body.dataset.ready = "true";
}

main();

// The page of one built-in system (/systems/{id}): the derivation on the left, the live
// column (live.js: 3D view, controls, sliders, plots, numbers, share link) on the right.

import { getDerivation, getSystem } from "./api.js";
import { renderChecks, renderSteps } from "./derivation.js";
import { el } from "./dom.js";
import { mountLive } from "./live.js";
import { readShared } from "./share.js";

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

  const n = system.coordinates.length;
  const shared = readShared(location.search, system.parameters, n, system.inputs.length);
  const liveP = mountLive($("live"), system, {
    ...shared,
    derivation: derivationP,
    onError: fail,
  });
  // the live column was started first (its session and 3D view take longest); the steps
  // are typeset as soon as they arrive, never waiting for the view (renderSteps gives
  // the thread back between slices, so both start together)
  derivationP
    .then(async (derivation) => {
      renderChecks($("checks"), derivation.checks);
      await renderSteps(derivationBox, derivation);
      derivationBox.setAttribute("aria-busy", "false");
      // a hook for tests and for measuring: when equations became visible
      document.body.dataset.equations = String(Math.round(performance.now()));
    })
    .catch((err) => fail("Could not load the derivation", err));

  const live = await liveP;
  // without a session the column plots a computed trajectory and says so itself
  if (live.session) document.body.dataset.session = live.session.id;
  $("page-status").hidden = true;
  document.body.dataset.ready = "true";
}

main();

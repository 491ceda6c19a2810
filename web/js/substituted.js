// "With the numbers in": D(q), C(q, q̇), g(q), B and the equations of motion with the
// current parameter values substituted on the server (POST /api/systems/{id}/substitute,
// LaTeX, 4 significant digits). The same answer carries θ evaluated, for the regressor view.

import { postSubstitute } from "./api.js";
import { el, throttle } from "./dom.js";
import { renderTex } from "./tex.js";
import { markScrolling } from "./fit.js";

// A slider drag asks at most this often; the server caches answers per parameter set.
const EVERY_MS = 200;

/** @typedef {import("./api.js").Substituted} Substituted */

/**
 * @param {HTMLElement} container
 * @param {string} systemId
 * @param {{onAnswer?: (answer: Substituted) => void}} [hooks]  e.g. the regressor view
 */
export function createSubstituted(container, systemId, { onAnswer } = {}) {
  const box = (key) => el("div", { class: "num-matrix", id: `sub-${key}` });
  const boxes = {
    mass_matrix: box("D"),
    coriolis_matrix: box("C"),
    gravity: box("g"),
    input_matrix: box("B"),
    equations: box("equations"),
  };
  const notes = el("p", { class: "muted sub-notes" });
  const labelled = (text, node) =>
    el("div", { class: "num-cell" }, el("span", { class: "num-label", text }), node);
  container.replaceChildren(
    el("div", { class: "num-row" }, labelled("D(q) =", boxes.mass_matrix)),
    el("div", { class: "num-row" }, labelled("C(q, q̇) =", boxes.coriolis_matrix)),
    el(
      "div",
      { class: "num-row" },
      labelled("g(q) =", boxes.gravity),
      labelled("B =", boxes.input_matrix),
    ),
    el("p", { class: "muted", text: "Equations of motion B u = D q̈ + C q̇ + g:" }),
    boxes.equations,
    notes,
  );

  let latest = 0;
  /** @param {Record<string, number>} params */
  const update = async (params) => {
    const ask = ++latest;
    try {
      const answer = /** @type {Substituted} */ (
        await postSubstitute(systemId, { params: { ...params } })
      );
      if (ask !== latest) return; // a newer slider value is on its way
      for (const [key, node] of Object.entries(boxes)) {
        const part = answer.results[key];
        if (part.latex) renderTex(node, part.latex, { display: key === "equations" });
        else node.replaceChildren(el("span", { class: "muted", text: part.note || "—" }));
        markScrolling(node); // a PUMA's g(q) is wider than the column: keyboard-scrollable
      }
      // a note already shown in place of its matrix is not repeated below
      const shown = new Set(Object.values(answer.results).map((part) => part.note));
      notes.textContent = answer.notes.filter((note) => !shown.has(note)).join("; ");
      container.dataset.params = JSON.stringify(answer.params);
      container.dataset.updated = String(performance.now());
      onAnswer?.(answer);
    } catch (err) {
      if (ask === latest) notes.textContent = `Substitution unavailable: ${err.message}`;
    }
  };
  return { update: throttle(update, EVERY_MS) };
}

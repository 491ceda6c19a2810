// The regressor view: τ = Y(q, q̇, q̈) θ with Y (symbolic, from the derivation) beside θ —
// each θ_j as the derivation writes it and its value at the current parameters (from the
// substitution answer) — for the regressor and for the base parameter set.

import { el } from "./dom.js";
import { renderTex, tex } from "./tex.js";

// A Y longer than this (the MLS arm's) starts collapsed.
const OPEN_LATEX = 3000;

/**
 * @typedef {{latex: string | null, note?: string, theta?: string[], theta_latex?: string[],
 *   regressor?: {latex: string | null}}} RegressorResult
 */

/**
 * @param {HTMLElement} container
 * @param {{results: {regressor: RegressorResult, base_parameters: RegressorResult}}} derivation
 */
export function createRegressor(container, derivation) {
  const { regressor, base_parameters: base } = derivation.results;
  const sets = [
    {
      key: "parameter_vector",
      title: "Y\\,\\theta = \\tau",
      Y: regressor.latex,
      theta: regressor.theta_latex,
      id: "theta",
    },
    {
      key: "base_parameters",
      title: "\\text{Base parameters: } Y_b\\,\\theta_b = \\tau",
      Y: base.regressor?.latex ?? null,
      theta: base.theta_latex,
      id: "theta-base",
    },
  ];
  /** @type {Map<string, HTMLElement[]>} */
  const cells = new Map();
  const parts = [];
  for (const set of sets) {
    if (!set.Y || !set.theta) {
      const note = set.key === "parameter_vector" ? regressor.note : base.note;
      parts.push(el("p", { class: "muted" }, tex(set.title), `: ${note || "not available"}`));
      continue;
    }
    const values = set.theta.map((_, j) =>
      el("td", { class: "theta-value", id: `${set.id}-${j + 1}`, text: "…" }),
    );
    cells.set(set.key, values);
    const table = el(
      "table",
      { class: "theta-table", id: `${set.id}-table` },
      el(
        "thead",
        {},
        el(
          "tr",
          {},
          el("th", { scope: "col", text: "j" }),
          el("th", { scope: "col" }, tex("\\theta_j")),
          el("th", { scope: "col", text: "value now" }),
        ),
      ),
      el(
        "tbody",
        {},
        ...set.theta.map((latex, j) =>
          el("tr", {}, el("td", { text: String(j + 1) }), el("td", {}, tex(latex)), values[j]),
        ),
      ),
    );
    const Y = el("div", { class: "num-matrix" });
    const yBox = el("details", { class: "regressor-Y" }, el("summary", { text: "Y(q, q̇, q̈) =" }), Y);
    if (set.Y.length <= OPEN_LATEX) {
      yBox.setAttribute("open", "");
      renderTex(Y, set.Y);
    } else {
      yBox.addEventListener("toggle", () => renderTex(Y, set.Y), { once: true });
    }
    parts.push(
      el("h3", { class: "regressor-title" }, tex(set.title)),
      el("div", { class: "regressor-row" }, yBox, table),
    );
  }
  container.replaceChildren(...parts);

  return {
    /** θ evaluated (the substitution answer's `parameter_vector`, `base_parameters`). */
    update(answer) {
      for (const [key, values] of cells) {
        const theta = answer[key];
        if (!theta) continue;
        values.forEach((cell, j) => {
          renderTex(cell, theta.latex[j]);
          cell.dataset.value = String(theta.values[j]);
        });
      }
    },
  };
}

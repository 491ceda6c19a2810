// The derivation widget: one collapsible <details> per step of
// GET /api/systems/{id}/derivation, rendered with KaTeX, and the list of checks.

import { el } from "./dom.js";
import { fitTex } from "./fit.js";

// Steps longer than this are rendered when first opened: the PUMA 560's matrix form
// alone is tens of kB of LaTeX, and rendering all of it up front would delay the page.
const EAGER_LATEX = 4000;

/**
 * Fill `container` with the steps. Returns after the open steps are rendered.
 * `only` (step ids) keeps those steps, in the derivation's order, numbered 1, 2, …
 * (a lesson shows the steps its text talks about).
 * @param {HTMLElement} container
 * Each step's math is shown in the layout that fits the column (fit.js): `latex`, or
 * `narrow` (matrices entry by entry) when `latex` is wider than the box.
 * @param {{steps: {id: string, title: string, latex: string, narrow?: string,
 *   text: string}[]}} derivation
 * @param {{only?: string[]}} [options]
 */
export function renderSteps(container, derivation, { only } = {}) {
  const list = el("ol", { class: "steps" });
  const keep = only ? new Set(only) : null;
  const steps = keep ? derivation.steps.filter((s) => keep.has(s.id)) : derivation.steps;
  steps.forEach((step, index) => {
    const math = el("div", { class: "step-math" });
    const details = el(
      "details",
      { class: "step", id: `step-${step.id}` },
      el(
        "summary",
        {},
        el("span", { class: "step-number", text: `${index + 1}` }),
        el("span", { class: "step-title", text: step.title }),
      ),
      step.text ? el("p", { class: "step-text", text: step.text }) : null,
      math,
    );
    const eager = step.latex.length <= EAGER_LATEX;
    if (eager) {
      details.setAttribute("open", "");
      fitTex(math, step.latex, step.narrow);
    } else {
      math.append(el("p", { class: "muted", text: "Long expressions: rendered when opened." }));
      details.addEventListener(
        "toggle",
        () => fitTex(math, step.latex, step.narrow),
        { once: true },
      );
    }
    list.append(el("li", {}, details));
  });
  container.replaceChildren(list);
}

/**
 * The symbolic and numeric checks the server ran on the derivation.
 * @param {HTMLElement} container
 * @param {Record<string, {ok: boolean, title: string, method: string, detail: string}>} checks
 */
export function renderChecks(container, checks) {
  const items = Object.entries(checks || {}).map(([key, check]) =>
    el(
      "li",
      { class: check.ok ? "check ok" : "check failed", "data-check": key },
      el("span", { class: "check-mark", "aria-hidden": "true", text: check.ok ? "✓" : "✗" }),
      el("span", { class: "visually-hidden", text: check.ok ? "passed: " : "failed: " }),
      el("span", { class: "check-title", text: check.title }),
      el("span", { class: "check-method muted", text: ` — ${check.method}` }),
      check.detail ? el("span", { class: "check-detail", text: ` ${check.detail}` }) : null,
    ),
  );
  container.replaceChildren(el("ul", { class: "checks" }, ...items));
}

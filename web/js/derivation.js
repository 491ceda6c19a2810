// The derivation widget: one collapsible <details> per step of
// GET /api/systems/{id}/derivation, rendered with KaTeX, and the list of checks.

import { el } from "./dom.js";
import { fitTex } from "./fit.js";

// Steps longer than this are rendered when first opened: the PUMA 560's matrix form
// alone is tens of kB of LaTeX, and rendering all of it up front would delay the page.
const EAGER_LATEX = 4000;

// Typesetting is done in slices of about this many ms, the page's thread given back
// between them: the 3D view's iframe starts on the same thread, and a click or a key
// must not wait for the planar elbow's dozen steps to be laid out at once.
const SLICE_MS = 12;

/** Give the thread back for a moment (input, the iframe's start-up, a paint). */
const yieldToPage = () =>
  new Promise((resolve) => {
    const s = /** @type {any} */ (globalThis).scheduler;
    if (s?.yield) s.yield().then(resolve);
    else setTimeout(resolve, 0);
  });

/** Whether `node` is in (or just below) the viewport: typeset those first. */
const inView = (/** @type {HTMLElement} */ node) => {
  const r = node.getBoundingClientRect();
  return r.bottom > 0 && r.top < innerHeight * 1.5;
};

/**
 * Fill `container` with the steps, and typeset their math straight away: the steps in
 * view first, then the rest in order, in slices that give the page's thread back between
 * them. Resolves once every open step is typeset (long ones wait until opened).
 * `only` (step ids) keeps those steps, in the derivation's order, numbered 1, 2, …
 * (a lesson shows the steps its text talks about).
 * @param {HTMLElement} container
 * Each step's math is shown in the layout that fits the column (fit.js): `latex`, or
 * `narrow` (matrices entry by entry) when `latex` is wider than the box.
 * @param {{steps: {id: string, title: string, latex: string, narrow?: string,
 *   text: string}[]}} derivation
 * @param {{only?: string[]}} [options]
 * @returns {Promise<void>}
 */
export async function renderSteps(container, derivation, { only } = {}) {
  const list = el("ol", { class: "steps" });
  const keep = only ? new Set(only) : null;
  const steps = keep ? derivation.steps.filter((s) => keep.has(s.id)) : derivation.steps;
  /** @type {{math: HTMLElement, step: any}[]} */
  const eager = [];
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
    if (step.latex.length <= EAGER_LATEX) {
      details.setAttribute("open", "");
      eager.push({ math, step });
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
  // the steps' titles and sentences at once; their math follows, slice by slice
  container.replaceChildren(list);
  const order = [...eager.filter((e) => inView(e.math)), ...eager.filter((e) => !inView(e.math))];
  let slice = performance.now();
  for (const { math, step } of order) {
    if (!math.isConnected) return; // replaced meanwhile (a new derivation)
    fitTex(math, step.latex, step.narrow);
    if (performance.now() - slice > SLICE_MS) {
      await yieldToPage();
      slice = performance.now();
    }
  }
}

/**
 * The symbolic and numeric checks the server ran on the derivation.
 * @param {HTMLElement} container
 * @param {import("./api.js").Derivation["checks"]} checks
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

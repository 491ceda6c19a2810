// LaTeX → KaTeX. KaTeX comes from npm (node_modules, served at /vendor/katex); the import
// map in system.html resolves the bare name "katex", so tsc checks it against its types.
import katex from "katex";

/**
 * Render `latex` into `node`. Errors show the source in red instead of throwing: one bad
 * step must not blank the whole derivation.
 * @param {HTMLElement} node
 * @param {string} latex
 * `long`: the server's own long derivation LaTeX (the PUMA's D(q) entry by entry), allowed
 * more macro expansions than KaTeX's default 1000 guard against runaway macros.
 * @param {{display?: boolean, long?: boolean}} [options]
 */
export function renderTex(node, latex, { display = false, long = false } = {}) {
  katex.render(latex, node, {
    displayMode: display,
    ...(long ? { maxExpand: 100000 } : {}),
    throwOnError: false,
    // the server writes \\ inside aligned and matrices; "ignore" keeps the console clean
    strict: "ignore",
    output: "htmlAndMathml",
  });
  return node;
}

/** A new <span> (or <div> when `display`) holding `latex` rendered. */
export function tex(latex, { display = false } = {}) {
  const node = document.createElement(display ? "div" : "span");
  return renderTex(node, latex, { display });
}

/** A numeric matrix or vector as a KaTeX bmatrix, entries through `fmt`. */
export function matrixLatex(rows, fmt) {
  const body = rows.map((row) => (Array.isArray(row) ? row : [row]).map(fmt).join(" & "));
  return `\\begin{bmatrix}${body.join(" \\\\ ")}\\end{bmatrix}`;
}

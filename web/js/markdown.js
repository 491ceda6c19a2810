// Lesson HTML from the server → the page. The server renders Markdown (markdown-it, raw
// HTML off, so its HTML is safe as innerHTML) and leaves the math for the browser:
// `<span class="math inline">TeX</span>`, `<div class="math block">TeX</div>`, the TeX
// HTML-escaped (textContent reads it back). Comparison boxes
// `<figure class="compare" data-verdict="agrees|differs">` get a verdict line here.

import { el } from "./dom.js";
import { renderTex } from "./tex.js";

/**
 * Render every math node under `root` with KaTeX (once: rendered nodes are marked).
 * @param {ParentNode} root
 * @returns {number} how many were rendered
 */
export function renderMath(root) {
  let count = 0;
  for (const node of root.querySelectorAll(".math.inline, .math.block")) {
    const math = /** @type {HTMLElement} */ (node);
    if (math.dataset.rendered) continue;
    renderTex(math, math.textContent || "", { display: math.classList.contains("block") });
    math.dataset.rendered = "true";
    count += 1;
  }
  return count;
}

const VERDICTS = {
  agrees: { mark: "✓", text: "The engine agrees with the printed result." },
  differs: { mark: "≠", text: "The engine's result differs from the printed one." },
};

/**
 * A verdict line at the top of each comparison box (a real element, not CSS content, so
 * screen readers say it), unless the server already wrote one.
 * @param {ParentNode} root
 */
export function markVerdicts(root) {
  for (const node of root.querySelectorAll("figure.compare")) {
    const figure = /** @type {HTMLElement} */ (node);
    const verdict = VERDICTS[figure.dataset.verdict || ""];
    if (!verdict || figure.querySelector(".compare-verdict")) continue;
    figure.prepend(
      el(
        "p",
        { class: "compare-verdict" },
        el("span", { class: "verdict-mark", "aria-hidden": "true", text: verdict.mark }),
        ` ${verdict.text}`,
      ),
    );
  }
}

/**
 * Put server HTML into `node` and render its math.
 * @param {HTMLElement} node
 * @param {string} html
 */
export function setLessonHtml(node, html) {
  node.innerHTML = html;
  markVerdicts(node);
  renderMath(node);
  return node;
}

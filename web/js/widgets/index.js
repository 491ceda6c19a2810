// The interactive parts of a lesson. The server writes each as
//   <div class="widget" data-widget="NAME" data-options="{…json…}" data-system="SYSTEM_ID">
// and mountWidgets(root) imports ./NAME.js for every such node and calls its
// `mount(node, options, systemId)`. A widget that fails shows its error in place; the
// rest of the lesson keeps working.
//
// Which widgets exist is said once, by the server's registry (content/source.py WIDGETS,
// one module of this folder each; tests/test_widget_registry.py keeps the two together):
// a lesson file that names another widget is refused when it is loaded, so the server
// writes no other name. The page still never imports from outside this folder: a name
// that is not a plain module name is refused here too.

import { errorText } from "../api.js";
import { el } from "../dom.js";

/** A widget's name: the name of its module in this folder, without ".js". */
const WIDGET_NAME = /^[a-z][a-z0-9-]*$/;

/**
 * Mount every widget under `root`. Resolves when all have mounted (or failed).
 * @param {ParentNode} root
 * @returns {Promise<void>}
 */
export async function mountWidgets(root) {
  const jobs = [];
  for (const node of root.querySelectorAll(".widget[data-widget]")) {
    const box = /** @type {HTMLElement} */ (node);
    if (box.dataset.mounted) continue;
    box.dataset.mounted = "true";
    jobs.push(mountOne(box));
  }
  await Promise.all(jobs);
}

/** @param {HTMLElement} box */
async function mountOne(box) {
  const name = box.dataset.widget || "";
  if (!WIDGET_NAME.test(name) || name === "index") {
    box.replaceChildren(el("p", { class: "status error", text: `Unknown widget "${name}".` }));
    return;
  }
  let options = {};
  try {
    options = JSON.parse(box.dataset.options || "{}");
  } catch {
    // the server writes valid JSON; a damaged attribute just means no options
  }
  box.setAttribute("aria-busy", "true");
  try {
    const module = await import(`./${name}.js`);
    await module.mount(box, options, box.dataset.system || "");
  } catch (err) {
    box.replaceChildren(
      el("p", {
        class: "status error",
        text: `The interactive part "${name}" could not start: ${errorText(err)}`,
      }),
    );
  } finally {
    box.setAttribute("aria-busy", "false");
  }
}

/**
 * The arguments of a widget's `mount`, whichever way it was called:
 * `mount(node, options, systemId)` (this module) or `mount(node, {options, system, lesson})`.
 * @param {HTMLElement} node
 * @param {any} second
 * @param {any} third
 * @returns {{options: Record<string, any>, system: string, lesson: any}}
 */
export function mountArguments(node, second, third) {
  if (typeof third === "string") return { options: second || {}, system: third, lesson: null };
  if (second && typeof second === "object" && "options" in second && "system" in second) {
    return {
      options: second.options || {},
      system: second.system || node.dataset.system || "",
      lesson: second.lesson || null,
    };
  }
  return { options: second || {}, system: node.dataset.system || "", lesson: null };
}

const SVG = "http://www.w3.org/2000/svg";

/**
 * An SVG element with its attributes and children (the widgets' pictures).
 * @param {string} tag @param {Record<string, string | number>} attrs
 * @param {...(Node | string)} children
 */
export function svg(tag, attrs = {}, ...children) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  node.append(...children);
  return node;
}

/**
 * A number in the page's style, with a Unicode minus and ×10ⁿ for very small or large.
 * @param {number} x
 * @param {number} [digits]
 */
export function formatValue(x, digits = 3) {
  if (!Number.isFinite(x)) return x > 0 ? "∞" : x < 0 ? "−∞" : "—";
  if (x === 0) return "0";
  const a = Math.abs(x);
  let s;
  if (a >= 1e-3 && a < 1e5) s = String(Number(x.toPrecision(digits)));
  else {
    const [m, e] = x.toExponential(digits - 1).split("e");
    const sup = String(Number(e)).replace(/[-0-9]/g, (c) => "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"["-0123456789".indexOf(c)]);
    s = `${m}×10${sup}`;
  }
  return s.replace(/^-/, "−");
}

// Display math that fits its column. The server sends a step (or a result) in two layouts:
// `latex` for a desktop column, long sums already broken into lines, and `narrow` for a
// phone, matrices entry by entry (d₁₁ = …, d₁₂ = …). Which one fits is known only once
// the browser has laid it out, so `fitTex` renders the wide one, measures it, and swaps in
// the narrow one when the box is too small (and back when it grows). Whatever still does
// not fit — a lesson's own wide formula, a PUMA summary — scrolls inside its box:
// `watchOverflow` marks it, so it shows a scrollbar and a shadow at the edge it hides,
// and takes keyboard focus (arrow keys scroll it).

import { renderTex } from "./tex.js";

/**
 * @typedef {{wide: string, narrow: string, shown: string, wideWidth: number,
 *   width: number, narrowAt: number, switches: number}} Fit
 */

/** @type {Map<HTMLElement, Fit>} */
const fits = new Map();

// A display box 1 px narrower than its content is rounding, not clipping.
const SLACK = 1;
// LaTeX this long is never as narrow as a column (the PUMA 560's 6×6 D(q), 70 kB, is
// 90 000 px wide and takes seconds to lay out): its narrow layout is shown straight away.
const NEVER_FITS = 20000;
// Showing a layout can change the width of its own box: a taller layout brings the
// page's scrollbar (~15 px), a grid column sized by its content follows it. Then "wide
// fits" and "narrow needed" alternate for ever, each swap undoing the reason for the
// last. So once narrow was chosen at some width, wide comes back only when the box has
// grown by more than a scrollbar since ...
const HYSTERESIS = 24;
// ... and a box that still swaps this often stays narrow (it fits more) and is let go.
const MAX_SWITCHES = 6;

// Boxes whose size changed, handled once per animation frame: a burst of resizes (a
// window dragged, a column of steps opening) costs one pass, and the re-rendering is
// done outside the observer's callback, so it cannot feed the observer in the same frame.
/** @type {Set<HTMLElement>} */
const pending = new Set();
let frame = 0;

const resized = new ResizeObserver((entries) => {
  for (const entry of entries) pending.add(/** @type {HTMLElement} */ (entry.target));
  if (!frame) frame = requestAnimationFrame(settle);
});

function settle() {
  frame = 0;
  const nodes = [...pending];
  pending.clear();
  for (const node of nodes) {
    if (!node.isConnected) continue;
    const fit = fits.get(node);
    if (!fit) {
      markOverflow(node);
      continue;
    }
    // only the width decides the layout: the height changes with every swap (and with
    // every mark), and reacting to it is how measuring would re-trigger itself
    const width = node.clientWidth;
    if (width === fit.width) continue;
    fit.width = width;
    choose(node);
  }
}

/** Render `fit`'s layout `which` into `node`. */
function show(node, fit, which) {
  renderTex(node, which === "narrow" ? fit.narrow : fit.wide, { display: true, long: true });
  if (fit.shown && fit.shown !== which) fit.switches += 1;
  fit.shown = which;
  node.dataset.layout = which;
  const display = /** @type {HTMLElement | null} */ (node.querySelector(".katex-display"));
  if (display) resized.observe(display);
}

/** Show the wide layout when it fits the box, else the narrow one. */
function choose(node) {
  const fit = /** @type {Fit} */ (fits.get(node));
  const room = node.clientWidth;
  if (room === 0) return; // not laid out (a closed <details>): decided when it opens
  // the wide layout's width is measured while it is shown (the narrow one shown, the last
  // measure stands: measuring would mean rendering the wide one again)
  if (fit.shown === "wide" || !fit.wideWidth) {
    if (fit.shown !== "wide") show(node, fit, "wide");
    fit.wideWidth = naturalWidth(node);
  }
  const inside = displayRoom(node);
  let want = fit.narrow && fit.wideWidth > inside + SLACK ? "narrow" : "wide";
  if (want === "wide" && fit.shown === "narrow" && room < fit.narrowAt + HYSTERESIS) {
    want = "narrow"; // grown by less than a scrollbar since narrow was chosen: stay
  }
  if (want !== fit.shown) {
    if (fit.switches >= MAX_SWITCHES) {
      // this box's width follows its content: settle on narrow and stop watching it
      if (fit.shown !== "narrow" && fit.narrow) show(node, fit, "narrow");
      resized.unobserve(node);
    } else {
      if (want === "narrow") fit.narrowAt = room;
      show(node, fit, want);
    }
  }
  const display = /** @type {HTMLElement | null} */ (node.querySelector(".katex-display"));
  if (display) markOverflow(display);
}

/** How wide `node`'s display math is when nothing constrains it. */
function naturalWidth(node) {
  const display = /** @type {HTMLElement | null} */ (node.querySelector(".katex-display"));
  if (!display) return 0;
  display.style.width = "max-content";
  const width = display.getBoundingClientRect().width;
  display.style.width = "";
  return width;
}

/** The width a .katex-display gets inside `node` (its content box). */
function displayRoom(node) {
  const style = getComputedStyle(node);
  return node.clientWidth - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
}

/**
 * Render display math into `node`, in whichever of the two layouts fits it; re-chosen
 * when the box changes size (a phone turned, a window resized, a <details> opened).
 * @param {HTMLElement} node
 * @param {string} wide
 * @param {string} [narrow]  the same math for a narrow column ("" or absent: none)
 */
export function fitTex(node, wide, narrow = "") {
  const fit = {
    wide,
    narrow: narrow && narrow !== wide ? narrow : "",
    shown: "",
    wideWidth: 0,
    width: -1, // not yet seen by the observer
    narrowAt: 0,
    switches: 0,
  };
  fits.set(node, fit);
  if (fit.narrow && wide.length > NEVER_FITS) {
    fit.wideWidth = Infinity; // not measured: known too wide
    show(node, fit, "narrow");
  } else {
    show(node, fit, "wide");
  }
  resized.observe(node);
  return node;
}

/** Boxes of inline math that scroll by themselves (markScrolling), re-marked with fonts. */
/** @type {Set<HTMLElement>} */
const scrollBoxes = new Set();

/**
 * Mark a box that scrolls its math sideways by itself (`overflow-x: auto`, such as the
 * live column's substituted matrices) as `markOverflow` marks display math: focusable
 * and named while its content is wider than it, so the keyboard can scroll it too.
 * Call it after each render of the box's content (its own size may not change).
 * @param {HTMLElement} box
 */
export function markScrolling(box) {
  if (!scrollBoxes.has(box)) {
    scrollBoxes.add(box);
    resized.observe(box); // not laid out yet (a closed <details>): marked when it is
  }
  markOverflow(box);
}

// KaTeX's fonts arrive after the first render; with them the math grows (its box does
// not, so no ResizeObserver hears of it): measure again.
document.fonts?.addEventListener("loadingdone", () => {
  for (const display of document.querySelectorAll(".katex-display")) {
    markOverflow(/** @type {HTMLElement} */ (display));
  }
  for (const box of scrollBoxes) {
    if (box.isConnected) markOverflow(box);
    else scrollBoxes.delete(box);
  }
  for (const [node, fit] of fits) {
    if (!node.isConnected) {
      fits.delete(node);
      continue;
    }
    // only the wide layout is re-measured: the fonts make math wider, never narrower, so
    // a narrow one stays right (and re-rendering the PUMA's wide D(q) takes seconds)
    if (fit.shown === "wide") choose(node);
  }
});

/**
 * Mark a .katex-display that is wider than its box as scrolling (class `scrolls`: a
 * scrollbar and edge shadows in style.css; focusable, so the keyboard can scroll it).
 * @param {HTMLElement} display
 */
function markOverflow(display) {
  if (display.clientWidth === 0) return;
  const over = display.scrollWidth > display.clientWidth + SLACK;
  if (over === display.classList.contains("scrolls")) return;
  display.classList.toggle("scrolls", over);
  if (over) {
    display.tabIndex = 0;
    display.setAttribute("role", "group");
    display.setAttribute("aria-label", "equation, wider than the page: scroll sideways");
  } else {
    display.removeAttribute("tabindex");
    display.removeAttribute("role");
    display.removeAttribute("aria-label");
  }
}

/**
 * Watch every .katex-display inside `root`, now and as they are rendered, and mark the
 * ones that overflow their box (see `markOverflow`).
 * @param {HTMLElement} root
 */
export function watchOverflow(root) {
  const observe = (/** @type {ParentNode} */ scope) => {
    for (const d of scope.querySelectorAll(".katex-display")) resized.observe(d);
  };
  observe(root);
  new MutationObserver((records) => {
    for (const record of records) {
      for (const added of record.addedNodes) {
        if (!(added instanceof HTMLElement)) continue;
        if (added.classList.contains("katex-display")) resized.observe(added);
        else observe(added);
      }
    }
  }).observe(root, { childList: true, subtree: true });
}

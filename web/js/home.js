// The home page: the course (lessons grouped by chapter, with this browser's progress)
// and the system explorer, one card per built-in system (both lists come from api.js).

import {
  DOCS_URL,
  derivationUrl,
  lessonPageUrl,
  listLessons,
  listSystems,
  systemPageUrl,
  systemUrl,
} from "./api.js";
import { lessonProgress } from "./progress.js";

// Enough of LaTeX to show symbol names on a card (no KaTeX on this page): \theta → θ,
// q_1 → q with a subscript 1.
const GREEK = {
  alpha: "α", beta: "β", gamma: "γ", delta: "δ", epsilon: "ε", zeta: "ζ", eta: "η",
  theta: "θ", iota: "ι", kappa: "κ", lambda: "λ", mu: "μ", nu: "ν", xi: "ξ", pi: "π",
  rho: "ρ", sigma: "σ", tau: "τ", phi: "φ", chi: "χ", psi: "ψ", omega: "ω", ell: "ℓ",
  Gamma: "Γ", Delta: "Δ", Theta: "Θ", Lambda: "Λ", Pi: "Π", Sigma: "Σ", Phi: "Φ",
  Psi: "Ψ", Omega: "Ω",
};

/** A LaTeX name with its Greek commands as letters: `\theta` → θ, `\ell_{c1}` → ℓ_{c1}. */
function plainLatex(latex) {
  return latex.replace(/\\([A-Za-z]+)/g, (m, name) => GREEK[name] ?? name);
}

/** DOM nodes of a LaTeX name, subscripts as <sub>: `\tau_{x}` → τ<sub>x</sub>. */
export function symbolNodes(latex) {
  const text = plainLatex(latex);
  const nodes = [];
  const re = /_(?:\{([^}]*)\}|(\w))/g;
  let last = 0;
  for (const m of text.matchAll(re)) {
    nodes.push(text.slice(last, m.index).replace(/[{}]/g, ""));
    nodes.push(el("sub", { text: (m[1] ?? m[2]).replace(/[{}]/g, "") }));
    last = m.index + m[0].length;
  }
  nodes.push(text.slice(last).replace(/[{}]/g, ""));
  return nodes.filter((n) => n !== "");
}

// Units that carry no information on a card (quaternion components are dimensionless).
const NO_UNIT = new Set(["", "-", "1"]);

function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = value;
    else node.setAttribute(key, value);
  }
  node.append(...children.filter((c) => c !== null && c !== undefined));
  return node;
}

function plural(n, word) {
  return `${n} ${word}${n === 1 ? "" : "s"}`;
}

function symbolList(items) {
  if (!items.length) return el("span", { class: "muted", text: "none" });
  const list = el("span", { class: "symbols" });
  for (const item of items) {
    const symbol = el(
      "span",
      { class: "symbol", title: item.description ? `${item.name}: ${item.description}` : item.name },
      ...symbolNodes(item.latex),
    );
    if (!NO_UNIT.has(item.unit)) symbol.append(el("span", { class: "unit", text: item.unit }));
    list.append(symbol);
  }
  return list;
}

function fact(label, value) {
  return el("div", { class: "fact" }, el("dt", { text: label }), el("dd", {}, value));
}

function systemCard(system) {
  const n = system.coordinates.length;
  const title = el("h3", {}, el("a", { href: systemPageUrl(system.id), text: system.title }));
  const badge = el("code", { class: "badge", text: system.id });
  return el(
    "article",
    { class: "card", "aria-labelledby": `sys-${system.id}` },
    el("header", { class: "card-head", id: `sys-${system.id}` }, title, badge),
    el("p", { class: "description", text: system.description || "" }),
    el(
      "dl",
      { class: "facts" },
      fact(plural(n, "coordinate"), symbolList(system.coordinates)),
      fact("parameters", el("span", { text: String(system.parameters.length) })),
      fact(system.inputs.length === 1 ? "input" : "inputs", symbolList(system.inputs)),
    ),
    system.source ? el("p", { class: "source", text: system.source }) : null,
    el(
      "nav",
      { class: "card-links", "aria-label": `${system.title} links` },
      el("a", { href: systemPageUrl(system.id), class: "primary", text: "Open" }),
      el("a", { href: derivationUrl(system.id), text: "Derivation JSON" }),
      el("a", { href: systemUrl(system.id), text: "System JSON" }),
      el("a", { href: DOCS_URL, class: "quiet", text: "API docs" }),
    ),
  );
}

function showStatus(status, message, kind) {
  status.hidden = false;
  status.className = `status ${kind}`;
  status.replaceChildren(message);
}

/** @typedef {import("./api.js").LessonSummary} LessonSummary */

/** This browser's progress on a lesson, as a short mark. */
function progressMark(slug, ids = null) {
  const p = lessonProgress(slug, ids);
  let kind = "new";
  let text = p.total ? `0/${p.total} solved` : "not started";
  if (p.total && p.solved === p.total) {
    kind = "done";
    text = `✓ ${p.solved}/${p.total} solved`;
  } else if ((p.opened || p.tried) && p.total) {
    kind = "started";
    text = `${p.solved}/${p.total} solved`;
  } else if (p.opened) {
    kind = "started";
    text = "opened";
  }
  return el("span", { class: "progress-mark", "data-progress": kind, text });
}

/**
 * @param {LessonSummary} lesson
 * @param {Map<string, string>} systemTitles
 */
function lessonItem(lesson, systemTitles) {
  const system = systemTitles.get(lesson.system) || lesson.system;
  const title = lesson.broken
    ? el("h4", { text: lesson.title || lesson.slug })
    : el("h4", {}, el("a", { href: lessonPageUrl(lesson.slug), text: lesson.title }));
  return el(
    "li",
    {
      class: lesson.broken ? "lesson-item broken" : "lesson-item",
      "data-slug": lesson.slug,
      "data-chapter": String(lesson.chapter),
    },
    el("span", { class: "lesson-order", "aria-hidden": "true", text: String(lesson.order) }),
    el("div", {}, title, el("p", { class: "lesson-summary", text: lesson.summary || "" })),
    el(
      "div",
      { class: "lesson-meta" },
      el("span", { class: "lesson-system", text: system }),
      lesson.broken
        ? el("span", { class: "progress-mark", "data-progress": "broken", text: "broken" })
        : progressMark(lesson.slug, lesson.exercises ?? null),
    ),
    // instructors need to see why a lesson is off: its file, line and message
    lesson.broken ? el("p", { class: "lesson-error", text: lesson.broken }) : null,
  );
}

/**
 * Lessons grouped by chapter, in the server's (chapter, order) sort.
 * @param {LessonSummary[]} lessons
 * @param {Map<string, string>} systemTitles
 */
function chapters(lessons, systemTitles) {
  /** @type {Map<number, LessonSummary[]>} */
  const groups = new Map();
  for (const lesson of lessons) {
    if (!groups.has(lesson.chapter)) groups.set(lesson.chapter, []);
    groups.get(lesson.chapter).push(lesson);
  }
  return [...groups].map(([chapter, items]) => {
    const id = `chapter-${chapter}`;
    const named = items.find((l) => l.chapter_title);
    return el(
      "section",
      { class: "chapter", "aria-labelledby": id, "data-chapter": String(chapter) },
      el(
        "h3",
        { id },
        el("span", { class: "chapter-number", text: `Chapter ${chapter}` }),
        el("span", { text: named ? named.chapter_title : "" }),
      ),
      el("ol", { class: "lesson-list" }, ...items.map((l) => lessonItem(l, systemTitles))),
    );
  });
}

function loadFailed(status, what, err) {
  showStatus(
    status,
    el(
      "span",
      {},
      el("strong", { text: `Could not load the ${what}. ` }),
      `${err.message}. `,
      err.status === 0 ? "Is the server running? " : "",
      "Try reloading the page.",
    ),
    "error",
  );
  status.setAttribute("role", "alert");
}

async function main() {
  const grid = document.getElementById("systems");
  const status = document.getElementById("systems-status");
  const count = document.getElementById("systems-count");
  const course = document.getElementById("chapters");
  const courseStatus = document.getElementById("lessons-status");
  grid.setAttribute("aria-busy", "true");
  showStatus(status, el("span", { class: "spinner", "aria-hidden": "true" }), "loading");
  status.append(" Loading the built-in systems…");
  // both at once; the lessons wait for the systems only to name them by their titles
  const systemsP = listSystems();
  const lessonsP = listLessons();
  /** @type {Map<string, string>} */
  const titles = new Map();
  try {
    const systems = await systemsP;
    for (const s of systems) titles.set(s.id, s.title);
    grid.replaceChildren(...systems.map(systemCard));
    count.textContent = `${systems.length}`;
    status.hidden = true;
  } catch (err) {
    loadFailed(status, "systems", err);
  } finally {
    grid.setAttribute("aria-busy", "false");
  }
  try {
    const lessons = await lessonsP;
    course.replaceChildren(...chapters(lessons, titles));
    document.getElementById("lessons-count").textContent = `${lessons.length}`;
    if (lessons.length) courseStatus.hidden = true;
    else showStatus(courseStatus, "No lessons yet: add Markdown files under lessons/.", "empty");
  } catch (err) {
    loadFailed(courseStatus, "lessons", err);
  } finally {
    course.setAttribute("aria-busy", "false");
    document.body.dataset.ready = "true";
  }
}

main();

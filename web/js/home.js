// The home page: one card per built-in system (the list comes from api.js).

import { DOCS_URL, derivationUrl, listSystems, systemPageUrl, systemUrl } from "./api.js";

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

async function main() {
  const grid = document.getElementById("systems");
  const status = document.getElementById("systems-status");
  const count = document.getElementById("systems-count");
  grid.setAttribute("aria-busy", "true");
  showStatus(status, el("span", { class: "spinner", "aria-hidden": "true" }), "loading");
  status.append(" Loading the built-in systems…");
  try {
    const systems = await listSystems();
    grid.replaceChildren(...systems.map(systemCard));
    count.textContent = `${systems.length}`;
    status.hidden = true;
  } catch (err) {
    showStatus(
      status,
      el(
        "span",
        {},
        el("strong", { text: "Could not load the systems. " }),
        `${err.message}. `,
        err.status === 0 ? "Is the server running? " : "",
        "Try reloading the page.",
      ),
      "error",
    );
    status.setAttribute("role", "alert");
  } finally {
    grid.setAttribute("aria-busy", "false");
  }
}

main();

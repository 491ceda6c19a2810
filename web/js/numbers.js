// The "numbers" view: D(q), C(q, q̇), g(q) at the live state from POST /dynamics, and the
// skew-symmetry check xᵀ(Ḋ − 2C)x ≈ 0 (Spong Theorem 6.3.1) evaluated live.

import { postDynamics } from "./api.js";
import { el, formatNumber, throttle } from "./dom.js";
import { matrixLatex, renderTex } from "./tex.js";

// Four updates a second: three small requests each, readable numbers, idle server.
const EVERY_MS = 250;
// Ḋ = dD/dt = Σ ∂D/∂q_i q̇_i is D's derivative along q̇: a central difference over ±H s of
// motion, D(q + H q̇) − D(q − H q̇) over 2H. Error O(H²) ≈ 1e-8 relative.
const H = 1e-4;

/**
 * @param {HTMLElement} container
 * @param {string} systemId
 */
export function createNumbers(container, systemId) {
  const boxes = {
    D: el("div", { class: "num-matrix", id: "num-D" }),
    C: el("div", { class: "num-matrix", id: "num-C" }),
    g: el("div", { class: "num-matrix", id: "num-g" }),
  };
  const skew = el("output", { id: "num-skew", text: "—" });
  const scale = el("output", { id: "num-skew-scale", text: "" });
  container.replaceChildren(
    el("div", { class: "num-row" }, labelled("D(q) =", boxes.D)),
    el("div", { class: "num-row" }, labelled("C(q, q̇) =", boxes.C), labelled("g(q) =", boxes.g)),
    el(
      "p",
      { class: "skew" },
      el("span", { text: "Skew check xᵀ(Ḋ − 2C)x = " }),
      skew,
      el("span", { class: "muted", text: " (x = (1, −2, 3, …)/|…|; " }),
      scale,
      el("span", { class: "muted", text: ")" }),
    ),
  );

  let busy = false;
  /** @param {{q: number[], qd: number[]}} state @param {Record<string, number>} params */
  const update = async (state, params) => {
    if (busy) return; // the next stream message brings a fresher state anyway
    busy = true;
    try {
      const { q, qd } = state;
      const here = await postDynamics(systemId, { params, q, qd });
      // 6×6 and 7×7 matrices fit the column only in a smaller type (they still scroll)
      container.classList.toggle("compact", qd.length > 4);
      renderTex(boxes.D, matrixLatex(here.mass_matrix, entryFormat(here.mass_matrix)));
      renderTex(boxes.C, matrixLatex(here.coriolis_matrix, entryFormat(here.coriolis_matrix)));
      renderTex(boxes.g, matrixLatex(here.gravity, entryFormat(here.gravity)));
      container.dataset.kinetic = String(here.kinetic_energy);
      container.dataset.d00 = String(here.mass_matrix[0][0]);
      let Ddot;
      if (qd.length === q.length) {
        const step = (sign) => q.map((x, i) => x + sign * H * qd[i]);
        const [plus, minus] = await Promise.all([
          postDynamics(systemId, { params, q: step(1), qd }),
          postDynamics(systemId, { params, q: step(-1), qd }),
        ]);
        Ddot = plus.mass_matrix.map((row, i) =>
          row.map((v, j) => (v - minus.mass_matrix[i][j]) / (2 * H)),
        );
      } else {
        // free_body: q̇ is the body twist, not dq/dt, and D = blockdiag(m·1, I_b) is constant
        Ddot = here.mass_matrix.map((row) => row.map(() => 0));
      }
      const n = qd.length;
      // not (1, −1, …): for the elbow in relative angles xᵀḊx and xᵀCx both vanish for
      // that x, and the check would show nothing; alternating, growing entries do not
      const norm = Math.sqrt((n * (n + 1) * (2 * n + 1)) / 6);
      const x = Array.from({ length: n }, (_, i) => ((i % 2 ? -1 : 1) * (i + 1)) / norm);
      const quad = (M) => x.reduce((s, xi, i) => s + xi * M[i].reduce((t, m, j) => t + m * x[j], 0), 0);
      const C = here.coriolis_matrix;
      const value = quad(Ddot.map((row, i) => row.map((v, j) => v - 2 * C[i][j])));
      const size = Math.abs(quad(Ddot)) + 2 * Math.abs(quad(C)) + Math.abs(quad(here.mass_matrix)) * 1e-9;
      skew.textContent = Math.abs(value) < 1e-300 ? "0" : value.toExponential(1);
      scale.textContent = `|xᵀḊx| + 2|xᵀCx| = ${formatNumber(size)}`;
      container.dataset.updated = String(performance.now());
    } catch (err) {
      skew.textContent = `unavailable: ${err.message}`;
    } finally {
      busy = false;
    }
  };
  return { update: throttle(update, EVERY_MS) };
}

/**
 * LaTeX for the entries of one matrix: 1.2 × 10⁻⁴ rather than "1.2e-4", and entries below
 * 1e-12 of the largest shown as 0 — they are rounding noise of the compiled expressions.
 */
function entryFormat(matrix) {
  const big = Math.max(...matrix.flat().map(Math.abs), 0);
  return (x) => {
    if (Math.abs(x) <= 1e-12 * big) return "0";
    return formatNumber(x).replace(/e([+-]?)(\d+)$/, (_, sign, exp) => {
      return `{\\times}10^{${sign === "-" ? "-" : ""}${exp}}`;
    });
  };
}

function labelled(text, node) {
  return el("div", { class: "num-cell" }, el("span", { class: "num-label", text }), node);
}

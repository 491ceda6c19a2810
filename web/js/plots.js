// Live plots of the session stream with uPlot (npm, served at /vendor/uplot): q(t) and
// the energies T, V, T + V, with the energy drift as a number.

import uPlot from "uplot";
import { el, formatNumber } from "./dom.js";

// 10 s of history at the 60 Hz display rate: enough to see a swing, cheap to redraw.
const KEEP = 600;
const COLORS = ["#3b4fd8", "#d8573b", "#2f9e44", "#ae3ec9", "#f08c00", "#1098ad", "#495057"];

/**
 * @param {HTMLElement} container
 * @param {{name: string, latex: string, unit: string}[]} coordinates
 */
export function createPlots(container, coordinates) {
  const qBox = el("figure", { class: "plot", id: "plot-q" });
  const eBox = el("figure", { class: "plot", id: "plot-energy" });
  const drift = el("output", { class: "drift", id: "energy-drift", text: "—" });
  const energyNow = el("output", { class: "energy-now", id: "energy-total", text: "—" });
  container.replaceChildren(
    qBox,
    eBox,
    el(
      "p",
      { class: "drift-row" },
      el("span", { text: "T + V = " }),
      energyNow,
      el("span", { text: " J · drift |ΔE| / E₀ since the last change: " }),
      drift,
    ),
  );

  const width = () => Math.max(260, Math.floor(container.clientWidth || 400));
  /** @type {number[][]} */
  let qData = [[], ...coordinates.map(() => [])];
  /** @type {number[][]} */
  let eData = [[], [], [], []];
  const axis = { stroke: "#555", grid: { stroke: "#eee" }, ticks: { stroke: "#ddd" } };
  /**
   * The options both charts share; only the title and the series differ.
   * @param {string} title
   * @param {object[]} series the y series (t is prepended)
   */
  const options = (title, series) => ({
    title,
    width: width(),
    height: 180,
    scales: { x: { time: false } },
    // values under the cursor only: with no cursor, a live legend shows "--"
    legend: { live: false },
    axes: [{ ...axis, label: "t (s)" }, { ...axis }],
    series: [{ label: "t" }, ...series],
  });
  const qPlot = new uPlot(
    options(
      "Coordinates q(t)",
      coordinates.map((c, i) => ({
        // uPlot legends are plain text: the coordinate's name, not its LaTeX
        label: c.name + (c.unit && c.unit !== "-" ? ` (${c.unit})` : ""),
        stroke: COLORS[i % COLORS.length],
        width: 1.5,
      })),
    ),
    /** @type {any} */ (qData),
    qBox,
  );
  const ePlot = new uPlot(
    options("Energies (J)", [
      { label: "T", stroke: COLORS[0], width: 1.5 },
      { label: "V", stroke: COLORS[1], width: 1.5 },
      { label: "T + V", stroke: "#111", width: 2 },
    ]),
    /** @type {any} */ (eData),
    eBox,
  );

  let e0 = NaN;
  let maxT = 0;
  let worst = 0;
  let lastT = -Infinity;
  let dirty = false;

  function draw() {
    dirty = false;
    qPlot.setData(/** @type {any} */ (qData));
    ePlot.setData(/** @type {any} */ (eData));
  }

  function clear() {
    qData = [[], ...coordinates.map(() => [])];
    eData = [[], [], [], []];
    restartDrift();
  }

  /** Energy changes when a parameter does: measure drift from the new value on. */
  function restartDrift() {
    e0 = NaN;
    maxT = 0;
    worst = 0;
    drift.textContent = "—";
  }

  new ResizeObserver(() => {
    qPlot.setSize({ width: width(), height: 180 });
    ePlot.setSize({ width: width(), height: 180 });
  }).observe(container);

  return {
    restartDrift,
    clear,
    /** One stream message `{t, q, kinetic_energy, potential_energy, …}`. */
    push(state) {
      if (state.t < lastT) clear(); // a reset restarts time
      lastT = state.t;
      const T = state.kinetic_energy;
      const V = state.potential_energy;
      qData[0].push(state.t);
      coordinates.forEach((_, i) => qData[i + 1].push(state.q[i]));
      eData[0].push(state.t);
      eData[1].push(T);
      eData[2].push(V);
      const E = T === null || V === null ? null : T + V;
      eData[3].push(E);
      if (qData[0].length > KEEP) {
        qData = qData.map((s) => s.slice(-KEEP));
        eData = eData.map((s) => s.slice(-KEEP));
      }
      if (E !== null) {
        energyNow.textContent = formatNumber(E);
        if (Number.isNaN(e0)) e0 = E;
        maxT = Math.max(maxT, Math.abs(T));
        // relative to the larger of |E₀| and T: E₀ may be ~0 for a mass released at V = 0
        const scale = Math.max(Math.abs(e0), maxT, 1e-12);
        worst = Math.max(worst, Math.abs(E - e0) / scale);
        drift.textContent = worst.toExponential(1);
      }
      if (!dirty) {
        dirty = true;
        requestAnimationFrame(draw);
      }
    },
  };
}

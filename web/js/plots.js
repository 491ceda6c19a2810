// Plots with uPlot (npm, served at /vendor/uplot): q(t), the energies T, V, T + V with the
// energy drift as a number, and — for a system with inputs — the input power P = τᵀq̇ and
// its work W = ∫P dt beside E − E₀, so the energy balance E(t) − E(0) = W(t) is visible,
// with its residual as a number; and, live, the derivation itself checked along the motion:
// the Euler–Lagrange residual |D q̈ + C q̇ + g − τ| the server evaluates on the integrator's
// states (q̈ from its velocities, simulation/derivation_check.py), beside the size of the
// terms it balances. Fed live from the session stream (`push`) or with a
// whole computed trajectory (`load`, from POST /simulate).

import uPlot from "uplot";
import { el, formatNumber } from "./dom.js";

// 10 s of history at the 60 Hz display rate: enough to see a swing, cheap to redraw.
const KEEP = 600;
const HEIGHT = 180;
// With no input P = W = 0 and E − E₀ is the integrator's 1e-9 J: a y axis at least this
// tall keeps that noise flat instead of magnifying it to the whole chart.
const MIN_SPAN = 0.2;
const COLORS = ["#3b4fd8", "#d8573b", "#2f9e44", "#ae3ec9", "#f08c00", "#1098ad", "#495057"];

/**
 * @typedef {{t: number, q: number[], kinetic_energy: number | null,
 *   potential_energy: number | null, power?: number | null, work?: number | null,
 *   params_version?: number, el_residual?: number | null, el_scale?: number | null}} State
 * @typedef {{t: number[], q: number[][], kinetic_energy: number[], potential_energy: number[],
 *   power?: number[], work?: number[]}} Trajectory
 */

/** A uPlot range function: the data's range, widened to at least `span` about its middle. */
function atLeast(span) {
  return (_u, min, max) => {
    if (min === null || max === null) return [-span / 2, span / 2];
    const mid = (min + max) / 2;
    const half = Math.max(((max - min) / 2) * 1.1, span / 2);
    return [mid - half, mid + half];
  };
}

/**
 * @param {HTMLElement} container
 * @param {{name: string, latex: string, unit: string}[]} coordinates
 * @param {{prefix?: string, inputs?: boolean}} [options]  `prefix` keeps the element ids of
 *   a second set of plots apart (ids are `${prefix}plot-q`, …); `inputs` adds the power chart
 */
export function createPlots(container, coordinates, { prefix = "", inputs = false } = {}) {
  const id = (name) => `${prefix}${name}`;
  const qBox = el("figure", { class: "plot", id: id("plot-q") });
  const eBox = el("figure", { class: "plot", id: id("plot-energy") });
  const pBox = inputs ? el("figure", { class: "plot", id: id("plot-power") }) : null;
  const drift = el("output", { class: "drift", id: id("energy-drift"), text: "—" });
  const energyNow = el("output", { class: "energy-now", id: id("energy-total"), text: "—" });
  const balance = el("output", { class: "balance", id: id("energy-balance"), text: "—" });
  const workNow = el("output", { class: "work-now", id: id("work-total"), text: "—" });
  const elNow = el("output", { class: "el-residual", id: id("el-residual"), text: "—" });
  const elScale = el("output", { class: "el-scale", id: id("el-scale"), text: "—" });
  const elWorst = el("output", { class: "el-worst", id: id("el-worst"), text: "—" });
  const elRow = el(
    "p",
    {
      class: "drift-row el-row",
      title:
        "The derived equation of motion evaluated on the simulation's own states: q̈ from " +
        "the change of the integrator's q̇ over a frame, not from the formula it integrates",
    },
    el("span", { text: "Derivation check |D q̈ + C q̇ + g − τ| = " }),
    elNow,
    el("span", { text: " of terms " }),
    elScale,
    el("span", { text: " · worst relative since the last change: " }),
    elWorst,
  );
  elRow.hidden = true; // until the stream sends one (a live, natural-form motion)
  // without inputs the power chart and the work row are absent: filtered out, since
  // replaceChildren would insert a null as the text "null"
  const parts = [
    qBox,
    eBox,
    pBox,
    el(
      "p",
      { class: "drift-row" },
      el("span", { text: "T + V = " }),
      energyNow,
      el("span", {
        // with inputs the energy changes by their work: the drift is that of E − W
        text: ` J · drift ${inputs ? "|ΔE − ΔW|" : "|ΔE|"} / E₀ since the last change: `,
      }),
      drift,
    ),
    inputs
      ? el(
          "p",
          { class: "drift-row" },
          el("span", { text: "Work of the inputs W = " }),
          workNow,
          el("span", { text: " J · energy balance (E − E₀) − (W − W₀) = " }),
          balance,
          el("span", { text: " J" }),
        )
      : null,
    elRow,
  ];
  container.replaceChildren(...parts.filter((part) => part !== null));

  const width = () => Math.max(260, Math.floor(container.clientWidth || 400));
  const empty = (k) => Array.from({ length: k }, () => /** @type {number[]} */ ([]));
  let qData = empty(coordinates.length + 1);
  let eData = empty(4);
  let pData = empty(4); // t, P, W, E − E₀ (shifted to W at the reference point)
  const axis = { stroke: "#555", grid: { stroke: "#eee" }, ticks: { stroke: "#ddd" } };
  /**
   * The options all charts share; only the title and the series differ.
   * @param {string} title
   * @param {object[]} series the y series (t is prepended)
   * @param {object} [y] options of the y scale
   */
  const options = (title, series, y = {}) => ({
    title,
    width: width(),
    height: HEIGHT,
    scales: { x: { time: false }, y },
    // values under the cursor only: with no cursor, a live legend shows "--"
    legend: { live: false },
    axes: [{ ...axis, label: "t (s)" }, { ...axis }],
    series: [{ label: "t" }, ...series],
  });
  const line = (label, stroke, width = 1.5) => ({ label, stroke, width });
  const qPlot = new uPlot(
    options(
      "Coordinates q(t)",
      // uPlot legends are plain text: the coordinate's name, not its LaTeX
      coordinates.map((c, i) =>
        line(c.name + (c.unit && c.unit !== "-" ? ` (${c.unit})` : ""), COLORS[i % COLORS.length]),
      ),
    ),
    /** @type {any} */ (qData),
    qBox,
  );
  const ePlot = new uPlot(
    options("Energies (J)", [
      line("T", COLORS[0]),
      line("V", COLORS[1]),
      line("T + V", "#111", 2),
    ]),
    /** @type {any} */ (eData),
    eBox,
  );
  const pPlot = pBox
    ? new uPlot(
        options("Inputs: power and work", [
          line("P (W)", COLORS[3]),
          line("W (J)", COLORS[2], 2),
          // dashed over W: where the balance holds the two lines are one
          { ...line("E − E₀ (J)", "#111", 1.5), dash: [6, 4] },
        ], { range: atLeast(MIN_SPAN) }),
        /** @type {any} */ (pData),
        pBox,
      )
    : null;

  // reference point of the drift and of the balance: the first state after a change
  let e0 = NaN;
  let w0 = 0;
  let maxT = 0;
  let worst = 0;
  let elWorstSeen = 0;
  let lastT = -Infinity;
  let version = NaN; // the session's params_version of the last state
  let dirty = false;

  function draw() {
    dirty = false;
    // the time of the newest sample drawn (for tests and tools: the plots are moving)
    const ts = qData[0];
    container.dataset.drawnT = ts.length ? String(ts[ts.length - 1]) : "";
    qPlot.setData(/** @type {any} */ (qData));
    ePlot.setData(/** @type {any} */ (eData));
    pPlot?.setData(/** @type {any} */ (pData));
  }
  function schedule() {
    if (!dirty) {
      dirty = true;
      requestAnimationFrame(draw);
    }
  }

  function clear() {
    qData = empty(coordinates.length + 1);
    eData = empty(4);
    pData = empty(4);
    lastT = -Infinity;
    restartDrift();
  }

  /** Energy changes when a parameter does: measure drift from the new value on. */
  function restartDrift() {
    e0 = NaN;
    maxT = 0;
    worst = 0;
    drift.textContent = "—";
    balance.textContent = "—";
    elWorstSeen = 0;
    elWorst.textContent = "—";
  }

  /** The server's Euler–Lagrange residual of this frame (none: paused, another form). */
  function showResidual(/** @type {State} */ state) {
    const r = state.el_residual;
    const scale = state.el_scale;
    if (r === null || r === undefined || scale === null || scale === undefined) return;
    elRow.hidden = false;
    const relative = r / Math.max(scale, 1e-12);
    elWorstSeen = Math.max(elWorstSeen, relative);
    elNow.textContent = r.toExponential(1);
    elScale.textContent = formatNumber(scale);
    elWorst.textContent = elWorstSeen.toExponential(1);
    elNow.dataset.value = String(r);
    elNow.dataset.relative = String(relative);
    elWorst.dataset.value = String(elWorstSeen);
  }

  /** Add one sample; returns nothing, the charts redraw on the next animation frame. */
  function add(t, q, T, V, P, W) {
    qData[0].push(t);
    coordinates.forEach((_, i) => qData[i + 1].push(q[i]));
    const E = T === null || V === null ? null : T + V;
    eData[0].push(t);
    eData[1].push(T);
    eData[2].push(V);
    eData[3].push(E);
    if (E !== null && Number.isNaN(e0)) {
      e0 = E;
      w0 = W ?? 0;
    }
    pData[0].push(t);
    pData[1].push(P ?? null);
    pData[2].push(W ?? null);
    pData[3].push(E === null ? null : E - e0 + w0);
    if (E === null) return;
    energyNow.textContent = formatNumber(E);
    maxT = Math.max(maxT, Math.abs(T));
    // relative to the larger of |E₀| and T: E₀ may be ~0 for a mass released at V = 0
    const scale = Math.max(Math.abs(e0), maxT, 1e-12);
    const hasWork = W !== null && W !== undefined;
    const residual = E - e0 - (hasWork ? W - w0 : 0);
    worst = Math.max(worst, Math.abs(residual) / scale);
    drift.textContent = worst.toExponential(1);
    if (hasWork) {
      workNow.textContent = formatNumber(W);
      balance.textContent = Math.abs(residual) < 1e-300 ? "0" : residual.toExponential(1);
      balance.dataset.value = String(residual);
      workNow.dataset.value = String(W);
    }
  }

  const resize = new ResizeObserver(() => {
    for (const plot of [qPlot, ePlot, pPlot]) plot?.setSize({ width: width(), height: HEIGHT });
  });
  resize.observe(container);

  return {
    restartDrift,
    clear,
    /** One stream message `{t, q, kinetic_energy, potential_energy, power, work, …}`. */
    push(/** @type {State} */ state) {
      if (state.t < lastT) clear(); // a reset restarts time
      lastT = state.t;
      // a parameter change makes E jump: the drift is measured from the first state
      // the server computed with the new values, not from when the slider moved
      if (state.params_version !== undefined && state.params_version !== version) {
        if (!Number.isNaN(version)) restartDrift();
        version = state.params_version;
      }
      add(
        state.t,
        state.q,
        state.kinetic_energy,
        state.potential_energy,
        state.power,
        state.work,
      );
      showResidual(state);
      if (qData[0].length > KEEP) {
        qData = qData.map((s) => s.slice(-KEEP));
        eData = eData.map((s) => s.slice(-KEEP));
        pData = pData.map((s) => s.slice(-KEEP));
      }
      schedule();
    },
    /** A whole computed trajectory (POST /simulate) replaces what is shown. */
    load(/** @type {Trajectory} */ tr) {
      clear();
      tr.t.forEach((t, k) =>
        add(
          t,
          tr.q[k],
          tr.kinetic_energy[k],
          tr.potential_energy[k],
          tr.power?.[k],
          tr.work?.[k],
        ),
      );
      lastT = Infinity; // a loaded trajectory is not extended by push
      schedule();
    },
    /** Stop following the size of the container (the column is being taken down). */
    destroy() {
      resize.disconnect();
      for (const plot of [qPlot, ePlot, pPlot]) plot?.destroy();
    },
  };
}

// Labelled range sliders: one per parameter, per input and per initial coordinate.
// Native <input type=range> gives keyboard control (arrows, Page Up/Down, Home/End) and
// a label for screen readers; the KaTeX symbol is inside the <label>.

import { el, formatNumber } from "./dom.js";
import { tex } from "./tex.js";

// Units that say nothing next to a number (quaternion components are dimensionless).
const NO_UNIT = new Set(["", "-", "1"]);

// PUMA 560 style names: inertial parameters of link i end in i (m3, Ixx3, Jm3, …);
// d1, a2, … are DH lengths, not link-local, so they stay in the general group.
const LINK_PARAM = /^(m|rx|ry|rz|Ixx|Iyy|Izz|Ixy|Iyz|Ixz|Jm|G)(\d+)$/;
// Above this many parameters the sliders are grouped per link and collapsed.
const GROUP_ABOVE = 20;

/**
 * @typedef {{name: string, latex: string, unit?: string, description?: string,
 *   min: number, max: number, value: number, step?: number}} SliderSpec
 */

/** Unit text for display: "kg m^2" → "kg m²". */
function unitText(unit) {
  return (unit || "").replace(/\^2/g, "²").replace(/\^3/g, "³").replace(/\^-1/g, "⁻¹");
}

// The <input type=range> moves over POSITIONS steps; the value it stands for comes from
// a map. The browser's own step grid starts at `min`, so a default like 0.8 on a
// 0.001 … 50 range would snap to 0.801; keeping the exact value until the slider moves
// avoids that, and a logarithmic map gives masses and inertias (ranges over decades)
// useful resolution near their defaults. Keyboard: ←/→ one position, PgUp/PgDn more.
const POSITIONS = 1000;

/** Maps between slider position (0 … count) and value, logarithmic when the range is wide. */
function scale(min, max, step) {
  if (step) {
    return {
      count: Math.round((max - min) / step),
      toValue: (pos) => Number((min + pos * step).toFixed(10)),
      toPos: (v) => Math.round((v - min) / step),
    };
  }
  if (min > 0 && max / min >= 100) {
    const r = Math.log(max / min);
    return {
      count: POSITIONS,
      toValue: (pos) => Number((min * Math.exp((r * pos) / POSITIONS)).toPrecision(3)),
      toPos: (v) => Math.round((POSITIONS * Math.log(v / min)) / r),
    };
  }
  return {
    count: POSITIONS,
    toValue: (pos) => Number((min + ((max - min) * pos) / POSITIONS).toPrecision(4)),
    toPos: (v) => Math.round((POSITIONS * (v - min)) / (max - min)),
  };
}

/**
 * One slider. `onInput(name, value)` fires while dragging and on keys. The value is in
 * the `data-value` attribute (the range input itself holds a position).
 * @param {SliderSpec} spec
 * @param {string} idPrefix
 * @param {(name: string, value: number) => void} onInput
 */
export function slider(spec, idPrefix, onInput) {
  const id = `${idPrefix}-${spec.name}`;
  const map = scale(spec.min, spec.max, spec.step);
  const input = /** @type {HTMLInputElement} */ (
    el("input", {
      type: "range",
      id,
      name: spec.name,
      min: "0",
      max: String(map.count),
      step: "1",
      "data-name": spec.name,
    })
  );
  const unit = NO_UNIT.has(spec.unit ?? "") ? "" : unitText(spec.unit);
  const output = el("output", { for: id, class: "slider-value" });
  let value = spec.value;
  const show = () => {
    output.textContent = `${formatNumber(value)}${unit ? ` ${unit}` : ""}`;
    input.setAttribute("aria-valuetext", output.textContent);
    input.dataset.value = String(value);
  };
  /** Set without firing `onInput` (a share link or a reset sets many at once). */
  const set = (v) => {
    value = v;
    input.value = String(Math.min(map.count, Math.max(0, map.toPos(v))));
    show();
  };
  set(spec.value);
  input.addEventListener("input", () => {
    value = map.toValue(Number(input.value));
    show();
    onInput(spec.name, value);
  });
  const label = el(
    "label",
    { for: id, class: "slider-label", title: spec.description || spec.name },
    tex(spec.latex),
    el("span", { class: "slider-name", text: spec.description || spec.name }),
  );
  const row = el("div", { class: "slider" }, label, input, output);
  return { element: row, input, set };
}

/**
 * The parameter sliders, grouped per link in collapsed <details> for large systems.
 * @param {HTMLElement} container
 * @param {import("./api.js").System["parameters"]} parameters
 * @param {Record<string, number>} values  current values (defaults or from a share link)
 * @param {(name: string, value: number) => void} onInput
 * @returns {Map<string, ReturnType<typeof slider>>}
 */
export function parameterSliders(container, parameters, values, onInput) {
  const sliders = new Map();
  /** @type {Map<string, HTMLElement>} */
  const groups = new Map();
  const grouped = parameters.length > GROUP_ABOVE;
  const general = el("div", { class: "slider-group" });
  container.replaceChildren(general);
  for (const p of parameters) {
    const [min, max] = parameterRange(p);
    const s = slider(
      { ...p, min, max, value: values[p.name] ?? p.default },
      "param",
      onInput,
    );
    sliders.set(p.name, s);
    const link = grouped ? LINK_PARAM.exec(p.name)?.[2] : undefined;
    if (!link) {
      general.append(s.element);
      continue;
    }
    let group = groups.get(link);
    if (!group) {
      group = el("div", { class: "slider-group" });
      container.append(
        el("details", { class: "link-group" }, el("summary", { text: `Link ${link}` }), group),
      );
      groups.set(link, group);
    }
    group.append(s.element);
  }
  return sliders;
}

/** The declared range, or a sensible one around the default when the API gives none. */
function parameterRange(p) {
  const span = Math.max(Math.abs(p.default) * 2, 1);
  const min = p.min ?? (p.default >= 0 ? 0 : p.default - span);
  const max = p.max ?? p.default + span;
  return [min, max];
}

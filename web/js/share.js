// The share link: the system is the path; parameters, initial state, constant inputs and
// speed the query (`?m2=1.2&q0=0.1,0.2&u=0,1.5&speed=0.5`), so a pasted link reopens the
// same view.

// The session's speed range (MIN_SPEED, MAX_SPEED of simulation/session.py).
const SPEED = [0.01, 10];

/**
 * Parameter values, initial state, inputs and speed from the page's own URL. Unknown
 * names, vectors of the wrong length and speeds out of range are ignored (the defaults
 * stand); parameter values are the server's to check.
 * @param {string} search
 * @param {{name: string}[]} parameters
 * @param {number} n  coordinates
 * @param {number} [m]  inputs
 */
export function readShared(search, parameters, n, m = 0) {
  const query = new URLSearchParams(search);
  /** @type {Record<string, number>} */
  const params = {};
  for (const p of parameters) {
    const raw = query.get(p.name);
    const value = raw === null ? NaN : Number(raw);
    if (Number.isFinite(value)) params[p.name] = value;
  }
  const rawSpeed = query.get("speed");
  const speed = rawSpeed === null ? NaN : Number(rawSpeed);
  return {
    params,
    q0: vector(query.get("q0"), n),
    qd0: vector(query.get("qd0"), n),
    input: m ? vector(query.get("u"), m) : null,
    speed: speed >= SPEED[0] && speed <= SPEED[1] ? speed : null,
  };
}

function vector(raw, n) {
  if (!raw) return null;
  const v = raw.split(",").map(Number);
  return v.length === n && v.every(Number.isFinite) ? v : null;
}

/**
 * The link to this view: only what differs from the defaults, to keep it short.
 * @param {string} base  the page's address without a query (origin + path)
 * @param {{name: string, default: number}[]} parameters
 * @param {Record<string, number>} params
 * @param {number[]} q0
 * @param {number[]} qd0
 * @param {{input?: number[], speed?: number, rest?: number[]}} [extra]  `rest` is the q0 a
 *   link need not carry (zeros; the free body's identity quaternion)
 */
export function shareUrl(base, parameters, params, q0, qd0, { input, speed, rest } = {}) {
  const query = new URLSearchParams();
  for (const p of parameters) {
    if (params[p.name] !== undefined && params[p.name] !== p.default) {
      query.set(p.name, String(params[p.name]));
    }
  }
  if (q0 && q0.some((x, i) => x !== (rest?.[i] ?? 0))) query.set("q0", q0.join(","));
  if (qd0 && qd0.some((x) => x !== 0)) query.set("qd0", qd0.join(","));
  if (input && input.some((x) => x !== 0)) query.set("u", input.join(","));
  if (speed !== undefined && speed !== 1) query.set("speed", String(speed));
  const text = query.toString();
  return `${base}${text ? `?${text}` : ""}`;
}

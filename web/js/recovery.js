// Recovery of a lost live session: the server restarted (or the worker process that held
// the session died: `serve --workers`), so the session and everything attached to it are
// gone.
//
// The page holds everything needed to rebuild it — its parameters, inputs, speed and the
// last state it was sent — so it need not lose the student's place:
//
//   const recovery = createRecovery({
//     probe: async () => "alive" | "gone",   // is the session still there? (throws when
//                                            //  the server cannot be reached)
//     restart: async () => { ... },          // start a new session from the page's record,
//                                            //  reconnect the view and the stream
//     reconnect: async () => { ... },        // the session lives: reattach what dropped
//     onStatus: (kind, text, reason) => {},  // "reconnecting" (and what noticed it),
//                                            //  "restarted", "reconnected", "failed"
//   });
//   recovery.lost("stream");   // whoever notices: a 404 or 502, a closed stream or viewer
//                              //  socket
//
// One recovery runs at a time (the stream, the viewer and a PATCH usually notice the
// same outage together). While the server is away it tries again with back-off (0.5 s,
// 1 s, 2 s, … up to 10 s) and says "reconnecting…"; a refusal that waiting will not
// change (a 4xx other than 404 and 429) ends it with the server's reason.

/** Back-off between attempts (ms); the last one repeats. */
export const DELAYS = [500, 1000, 2000, 4000, 8000, 10000];
export const RESTARTED = "The simulation restarted (the server was away).";
export const RECONNECTING = "reconnecting…";

/**
 * Whether an error means "try again later": the server could not be reached (status 0),
 * is starting or overloaded (5xx, 429).
 * @param {any} err
 */
export function transient(err) {
  const status = typeof err?.status === "number" ? err.status : 0;
  return status === 0 || status === 429 || status >= 500;
}

/**
 * Whether a failed call about one session says the session is gone: 404 (the server has
 * no such session), or 502 from the nginx in front of `lagrangelab serve --workers` (the
 * worker process that held it is down; the session died with it, whether or not the
 * worker comes back). A new session is then made on a live worker.
 * @param {any} err
 */
export function sessionGone(err) {
  return err?.status === 404 || err?.status === 502;
}

/**
 * @typedef {"reconnecting" | "restarted" | "reconnected" | "failed"} RecoveryStatus
 * @typedef {{
 *   probe: () => Promise<"alive" | "gone">,
 *   restart: () => Promise<void>,
 *   reconnect?: () => Promise<void>,
 *   onStatus: (kind: RecoveryStatus, text: string, reason?: string) => void,
 *   delays?: number[],
 *   sleep?: (ms: number) => Promise<void>,
 * }} RecoveryOptions
 */

/**
 * @param {RecoveryOptions} options
 */
export function createRecovery({
  probe,
  restart,
  reconnect,
  onStatus,
  delays = DELAYS,
  sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms)),
}) {
  /** @type {Promise<void> | null} */
  let running = null;
  let stopped = false;
  let attempts = 0;

  async function recover(/** @type {string} */ reason) {
    onStatus("reconnecting", RECONNECTING, reason);
    for (let k = 0; !stopped; k++) {
      attempts++;
      try {
        // a 404 and a closed stream with code 4404 say it outright; anything else may
        // be a short drop of one connection, with the session still there
        const state = reason === "gone" ? "gone" : await probe();
        if (stopped) return;
        if (state === "alive") {
          await reconnect?.();
          onStatus("reconnected", "");
        } else {
          await restart();
          onStatus("restarted", RESTARTED);
        }
        return;
      } catch (err) {
        if (stopped) return;
        if (!transient(err)) {
          onStatus("failed", `The simulation could not restart: ${err?.message || err}`);
          return;
        }
        reason = "unknown"; // after an outage, ask again whether the session survived
      }
      await sleep(delays[Math.min(k, delays.length - 1)]);
    }
  }

  return {
    /** Something noticed the session (or a connection to it) is lost. */
    lost(/** @type {string} */ reason = "unknown") {
      if (stopped || running) return running;
      running = recover(reason).finally(() => {
        running = null;
      });
      return running;
    },
    /** True while a recovery is under way. */
    get busy() {
      return running !== null;
    },
    /** How many attempts were made in all (for tests and tools). */
    get attempts() {
      return attempts;
    },
    /** Give up for good (the page is closing). */
    stop() {
      stopped = true;
    },
  };
}

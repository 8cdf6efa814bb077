// Background jobs (simulations and sweeps): start, follow the progress, cancel, fetch the
// result. A small client-side queue keeps at most MAX_RUNNING jobs on the server at once and
// waits out a 429 (Retry-After) instead of failing. Each job shows as a row in the Jobs list
// with a progress bar and a cancel button.
//
// Progress is polled (GET /api/jobs/{id}) rather than streamed from /events: an SSE stream
// holds one of the browser's six HTTP/1.1 connections to the server for the whole job, and
// two running jobs plus the live design requests of a slider drag and the comparators
// would then queue behind each other.

import * as api from "./api.js";

const MAX_RUNNING = 2;
const POLL_MS = 120;
const KEEP_ROWS = 8;

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export class Jobs {
  constructor(listEl) {
    this.list = listEl;
    this.running = 0;
    this.waiting = [];
    this.seq = 0;
  }

  /**
   * Queues a job. `start` is () => Promise<{id}> (api.startSimulation / startSweep).
   * Returns a handle { promise, cancel(), id } whose promise resolves to the result, or
   * rejects with the ApiError, or with an Error named "Cancelled".
   */
  run(label, start) {
    const row = this.row(label);
    const handle = { id: null, cancelled: false, row };
    handle.cancel = async () => {
      handle.cancelled = true;
      row.status.textContent = "cancelling…";
      if (handle.id) {
        try {
          await api.cancelJob(handle.id);
        } catch {
          // finished or evicted meanwhile: the poll loop reports what happened
        }
      }
    };
    row.button.addEventListener("click", () => handle.cancel());
    handle.promise = this.acquire().then(async () => {
      try {
        return await this.follow(handle, start);
      } finally {
        this.release();
      }
    });
    handle.promise.catch(() => {});
    return handle;
  }

  async acquire() {
    if (this.running < MAX_RUNNING) {
      this.running++;
      return;
    }
    await new Promise((resolve) => this.waiting.push(resolve));
    this.running++;
  }

  release() {
    this.running--;
    const next = this.waiting.shift();
    if (next) next();
  }

  async follow(handle, start) {
    const { row } = handle;
    const cancelled = () => {
      this.finish(row, "cancelled", "cancelled");
      const e = new Error("cancelled");
      e.name = "Cancelled";
      return e;
    };
    if (handle.cancelled) throw cancelled();
    let started;
    for (;;) {
      try {
        started = await start();
        break;
      } catch (e) {
        if (e.status === 429 && !handle.cancelled) {
          row.status.textContent = "queue full, waiting…";
          await sleep(1000 * Math.min(5, Number(e.retryAfter) || 1));
          continue;
        }
        this.finish(row, "failed", e.message);
        throw e;
      }
    }
    handle.id = started.id;
    row.el.dataset.jobId = started.id;
    if (handle.cancelled) {
      try {
        await api.cancelJob(handle.id);
      } catch {
        // already gone
      }
    }
    for (;;) {
      let j;
      try {
        j = await api.job(handle.id);
      } catch (e) {
        this.finish(row, "failed", e.message);
        throw e;
      }
      const p = Math.max(0, Math.min(1, Number(j.progress) || 0));
      row.progress.value = p;
      row.el.dataset.progress = String(p);
      if (j.status === "done") {
        row.progress.value = 1;
        this.finish(row, "done", "done");
        let result = j.result;
        if (result === undefined || result === null) result = await api.api(api.jobResultUrl(handle.id));
        return result;
      }
      if (j.status === "failed") {
        const msg = j.error?.message ?? j.error ?? "failed";
        this.finish(row, "failed", String(msg));
        const e = new api.ApiError(500, j.error?.code ?? "job_failed", String(msg), j.error?.field ?? null);
        throw e;
      }
      if (j.status === "cancelled") throw cancelled();
      row.status.textContent = handle.cancelled ? "cancelling…" : `${j.status} ${Math.round(p * 100)} %`;
      await sleep(POLL_MS);
    }
  }

  row(label) {
    this.list.querySelector(".none")?.remove();
    const el = document.createElement("li");
    el.className = "job running";
    el.dataset.job = String(++this.seq);
    const name = document.createElement("span");
    name.className = "jlabel";
    name.textContent = label;
    const status = document.createElement("span");
    status.className = "jstatus";
    status.textContent = "queued";
    const progress = document.createElement("progress");
    progress.max = 1;
    progress.value = 0;
    progress.setAttribute("aria-label", `${label} progress`);
    const button = document.createElement("button");
    button.type = "button";
    button.textContent = "Cancel";
    button.className = "cancel";
    button.setAttribute("aria-label", `Cancel ${label}`);
    const head = document.createElement("span");
    head.append(name, " · ", status);
    el.append(head, button, progress);
    this.list.prepend(el);
    while (this.list.children.length > KEEP_ROWS) this.list.lastElementChild.remove();
    return { el, status, progress, button };
  }

  finish(row, cls, text) {
    row.el.classList.remove("running");
    row.el.classList.add(cls);
    row.el.dataset.status = cls;
    row.status.textContent = text;
    row.button.disabled = true;
    row.button.hidden = true;
  }
}

// The downloads panel: the profile (JSON, CSV) at the 2 kHz controller rate, the last sweep
// and the last simulation (CSV), one click each; a failure is shown under the buttons.

import * as api from "./api.js";
import { clearErrors, showError } from "./errors.js";
import { fullReq, state } from "./page.js";
import { lastSimId } from "./simulation.js";
import { lastSweepId } from "./sweep.js";

const $ = (id) => document.getElementById(id);

async function dl(fn) {
  clearErrors("download");
  try {
    await fn();
  } catch (e) {
    showError("download", { message: e.message, field: "download" });
  }
}

export function bind() {
  $("dl-profile-json").addEventListener("click", () =>
    dl(() => api.download("/api/design", "cmdshape-profile.json", { method: "POST", body: fullReq(state) })),
  );
  $("dl-profile-csv").addEventListener("click", () =>
    dl(() => api.download("/api/design?format=csv", "cmdshape-profile.csv", { method: "POST", body: fullReq(state) })),
  );
  $("dl-sweep-csv").addEventListener("click", () =>
    dl(() => api.download(api.jobResultUrl(lastSweepId(), "csv"), "cmdshape-sweep.csv")),
  );
  $("dl-sim-csv").addEventListener("click", () =>
    dl(() => api.download(api.jobResultUrl(lastSimId(), "csv"), "cmdshape-simulation.csv")),
  );
}

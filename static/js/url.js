// The page's state in its URL: written (debounced) on every change, so a design can be
// bookmarked, shared and reloaded. Reading it is state.js `fromUrl`.

import { toQuery } from "./state.js";

let urlTimer = null;

export function writeUrl(state) {
  clearTimeout(urlTimer);
  urlTimer = setTimeout(() => history.replaceState(null, "", `?${toQuery(state)}`), 120);
}

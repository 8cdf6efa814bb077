// DOM writes that skip a value the element already has. A slider step rewrites most of the
// page's texts, and most of them come out the same: writing the same text still replaces the
// text node, which the next frame then lays out again.

const html = new WeakMap(); // element → the markup last written

/** Sets `el`'s text to `text` unless it is that already. */
export function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

/** Sets `el`'s markup to `markup` unless this function last wrote just that. */
export function setHtml(el, markup) {
  if (html.get(el) === markup) return;
  el.innerHTML = markup;
  html.set(el, markup);
}
